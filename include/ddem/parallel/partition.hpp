#pragma once
// What a domain decomposition looks like (infrastructure): the report the partitioner
// (cell_partition.hpp) fills and the solver completes with its ghost counts.
#include <cstdint>
#include <vector>

namespace ddem {

struct PartitionReport {
  std::int64_t edge_cut = 0;
  std::vector<std::int64_t> owned_per_rank;
  std::vector<std::int64_t> ghost_per_rank;  ///< filled by the simulation after the ghost build
  double imbalance = 1.0;                    ///< max over mean of vertex weight per part
};

}  // namespace ddem
