#include "ddem/parallel/partition.hpp"

#include <metis.h>

#include <algorithm>
#include <limits>
#include <numeric>
#include <stdexcept>
#include <string>

namespace ddem {

std::vector<int> partition_particles(MPI_Comm comm, std::size_t n,
                                     const std::vector<CandidatePair>& pairs,
                                     PartitionReport* report) {
  int rank = 0, size = 1;
  MPI_Comm_rank(comm, &rank);
  MPI_Comm_size(comm, &size);
  std::vector<int> owner(n, 0);
  std::vector<idx_t> degree(n, 0);
  for (const auto& pr : pairs) {
    ++degree[pr.a];
    ++degree[pr.b];
  }
  std::int64_t edge_cut = 0;
  if (size > 1 && n > static_cast<std::size_t>(std::numeric_limits<idx_t>::max()))
    throw std::runtime_error("partition: particle count exceeds METIS 32-bit idx_t");
  if (size > 1 && n > 0) {
    int status = METIS_OK;  // decided on rank 0, known to all so that all fail together
    if (rank == 0) {
      // CSR adjacency of the undirected graph.
      std::vector<idx_t> xadj(n + 1, 0), adjncy(2 * pairs.size()), vwgt(n), part(n, 0);
      for (std::size_t i = 0; i < n; ++i) xadj[i + 1] = xadj[i] + degree[i];
      std::vector<idx_t> fill(xadj.begin(), xadj.end() - 1);
      for (const auto& pr : pairs) {
        adjncy[fill[pr.a]++] = static_cast<idx_t>(pr.b);
        adjncy[fill[pr.b]++] = static_cast<idx_t>(pr.a);
      }
      for (std::size_t i = 0; i < n; ++i) vwgt[i] = degree[i] + 1;
      idx_t nvtxs = static_cast<idx_t>(n), ncon = 1, nparts = size, objval = 0;
      idx_t options[METIS_NOPTIONS];
      METIS_SetDefaultOptions(options);
      options[METIS_OPTION_SEED] = 12345;  // reproducible partitions
      status =
          METIS_PartGraphKway(&nvtxs, &ncon, xadj.data(), adjncy.data(), vwgt.data(), nullptr,
                              nullptr, &nparts, nullptr, nullptr, options, &objval, part.data());
      std::copy(part.begin(), part.end(), owner.begin());
      edge_cut = objval;
    }
    MPI_Bcast(&status, 1, MPI_INT, 0, comm);
    if (status != METIS_OK)
      throw std::runtime_error("partition: METIS_PartGraphKway failed with status " +
                               std::to_string(status));
    MPI_Bcast(owner.data(), static_cast<int>(n), MPI_INT, 0, comm);
    MPI_Bcast(&edge_cut, 1, MPI_INT64_T, 0, comm);
  }
  if (report) {
    report->edge_cut = edge_cut;
    report->owned_per_rank.assign(size, 0);
    std::vector<double> weight(size, 0.0);
    for (std::size_t i = 0; i < n; ++i) {
      ++report->owned_per_rank[owner[i]];
      weight[owner[i]] += degree[i] + 1;
    }
    const double mean = std::accumulate(weight.begin(), weight.end(), 0.0) / size;
    report->imbalance = mean > 0 ? *std::max_element(weight.begin(), weight.end()) / mean : 1.0;
  }
  return owner;
}

}  // namespace ddem
