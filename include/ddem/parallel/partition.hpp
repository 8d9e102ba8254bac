#pragma once
// Initial domain decomposition (infrastructure): METIS k-way partition of the particle
// interaction graph. Vertices are particles weighted by their contact count plus one; edges are
// the candidate pairs (bonds and near neighbors).
#include <mpi.h>

#include <cstdint>
#include <vector>

#include "ddem/core/candidate_pair.hpp"

namespace ddem {

struct PartitionReport {
  std::int64_t edge_cut = 0;
  std::vector<std::int64_t> owned_per_rank;
  std::vector<std::int64_t> ghost_per_rank;  ///< filled by the simulation after the ghost build
  double imbalance = 1.0;                    ///< max over mean of vertex weight per part
};

/// Owner rank of each of the n particles of a specimen every rank holds in full. `pairs`
/// index that full set. Rank 0 runs METIS and broadcasts, so all ranks get the same answer.
/// One part: everything on rank 0 without calling METIS (METIS fails for one part).
std::vector<int> partition_particles(MPI_Comm comm, std::size_t n,
                                     const std::vector<CandidatePair>& pairs,
                                     PartitionReport* report = nullptr);

}  // namespace ddem
