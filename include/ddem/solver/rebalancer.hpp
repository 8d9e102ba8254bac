#pragma once
// Dynamic load balancing (solver part): measures the per-rank work, decides when to
// repartition, and computes new owners from the interaction graph with METIS; the particles
// then move with migrate_particles (parallel/migration.hpp).
#include <mpi.h>

#include <cstdint>
#include <utility>
#include <vector>

#include "ddem/core/contacts.hpp"
#include "ddem/core/particles.hpp"
#include "ddem/io/scenario.hpp"
#include "ddem/parallel/halo.hpp"
#include "ddem/parallel/partition.hpp"

namespace ddem {

class Rebalancer {
 public:
  /// Max over mean of per-rank work (owned particles plus their contacts). Collective.
  static double load_imbalance(MPI_Comm comm, const ParticleStore& p, const ContactStore& c);

  /// Collective: records the owned and ghost counts per rank and the imbalance of the current
  /// decomposition as a partition event at `step`.
  void report(MPI_Comm comm, const ParticleStore& p, const ContactStore& c, std::int64_t step);

  /// True when periodic repartitioning is due before step + 1.
  static bool periodic_due(const PartitionSpec& spec, int ranks, std::int64_t step);

  /// Collective, after a rebuild: true if the imbalance calls for repartitioning. Only if it
  /// can help: METIS itself leaves a few percent, so a threshold below what the last partition
  /// achieved would trigger at every rebuild.
  bool worth_repartitioning(MPI_Comm comm, const PartitionSpec& spec, const ParticleStore& p,
                            const ContactStore& c) const;

  /// Collective: the destination rank of every owned particle (per local index) from a METIS
  /// k-way partition of the cell graph of the current pairs (parallel/cell_partition.hpp):
  /// vertices are cells of a grid over the current positions (weight: particles plus the pairs
  /// they head), edges the pairs between cells, refined at the particle level through `halo`
  /// (the one of p's ghosts). Fills current() with the edge cut and balance.
  std::vector<int> destinations(MPI_Comm comm, ParticleStore& p, const ContactStore& c,
                                std::int64_t n_global, Halo& halo);

  /// After report() of a fresh partition: its imbalance becomes the reference for
  /// worth_repartitioning.
  void mark_partitioned() { imbalance_after_partition_ = history_.back().second.imbalance; }
  void set_reference_imbalance(double imbalance) { imbalance_after_partition_ = imbalance; }

  /// The current decomposition's report (edge cut from METIS, counts from report()).
  PartitionReport& current() { return current_; }
  const PartitionReport& current() const { return current_; }
  const std::vector<std::pair<std::int64_t, PartitionReport>>& history() const { return history_; }

 private:
  PartitionReport current_;
  std::vector<std::pair<std::int64_t, PartitionReport>> history_;
  double imbalance_after_partition_ = 1.0;
};

}  // namespace ddem
