#include "ddem/solver/rebalancer.hpp"

#include <algorithm>
#include <numeric>

#include "ddem/parallel/cell_partition.hpp"
#include "ddem/parallel/collective.hpp"

namespace ddem {

double Rebalancer::load_imbalance(MPI_Comm comm, const ParticleStore& p, const ContactStore& c) {
  const int size = size_of(comm);
  const std::vector<std::uint32_t> pairs = c.owned_pair_counts(p);
  const double work =
      static_cast<double>(p.n_owned) + std::accumulate(pairs.begin(), pairs.end(), 0.0);
  const double sum = global_sum(comm, work), max = global_max(comm, work);
  const double mean = sum / size;
  return mean > 0 ? max / mean : 1.0;
}

void Rebalancer::report(MPI_Comm comm, const ParticleStore& p, const ContactStore& c,
                        std::int64_t step) {
  const std::vector<std::int64_t> counts = {static_cast<std::int64_t>(p.n_owned),
                                            static_cast<std::int64_t>(p.n_ghost())};
  const std::vector<std::int64_t> all = all_gather_equal(comm, counts);
  const std::size_t ranks = all.size() / 2;
  current_.owned_per_rank.resize(ranks);
  current_.ghost_per_rank.resize(ranks);
  for (std::size_t r = 0; r < ranks; ++r) {
    current_.owned_per_rank[r] = all[2 * r];
    current_.ghost_per_rank[r] = all[2 * r + 1];
  }
  current_.imbalance = load_imbalance(comm, p, c);
  history_.push_back({step, current_});
}

bool Rebalancer::periodic_due(const PartitionSpec& spec, int ranks, std::int64_t step) {
  return spec.enabled && spec.every > 0 && ranks > 1 && (step + 1) % spec.every == 0;
}

bool Rebalancer::worth_repartitioning(MPI_Comm comm, const PartitionSpec& spec,
                                      const ParticleStore& p, const ContactStore& c) const {
  if (!spec.enabled || size_of(comm) == 1) return false;
  const double imbalance = load_imbalance(comm, p, c);
  return imbalance > spec.imbalance_threshold && imbalance > 1.05 * imbalance_after_partition_;
}

std::vector<int> Rebalancer::destinations(MPI_Comm comm, ParticleStore& p, const ContactStore& c,
                                          std::int64_t n_global, Halo& halo) {
  std::vector<CandidatePair> pairs(c.size());
  for (std::size_t k = 0; k < c.size(); ++k) pairs[k] = {c.a[k], c.b[k]};
  const CellGrid grid = make_cell_grid(comm, p, n_global);
  return cell_graph_destinations(comm, p, pairs, grid, size_of(comm), &current_, &halo);
}

}  // namespace ddem
