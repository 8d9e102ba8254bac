#pragma once
// A distributed sort (infrastructure, no physics): sample sort by regular sampling, so that no
// rank ever holds more than about twice its share. Used where a global order must be assigned
// to items spread over the ranks (new particle ids along a cell grid after a packing).
#include <mpi.h>

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <type_traits>
#include <vector>

#include "ddem/parallel/collective.hpp"
#include "ddem/parallel/exchange.hpp"

namespace ddem {

/// Collective over comm. `less` is a strict total order (no two items equal). Post: rank r
/// holds the r-th run of the globally sorted sequence of every rank's items (ranks in order,
/// runs of any length, together a permutation of all items); the return value is the number of
/// items on lower ranks (the global position of this rank's first item). T trivially copyable.
template <class T, class Less>
std::int64_t sort_globally(MPI_Comm comm, std::vector<T>& items, Less less) {
  static_assert(std::is_trivially_copyable_v<T>);
  std::sort(items.begin(), items.end(), less);
  const int size = size_of(comm);
  if (size > 1) {
    // Regular samples: `size` items evenly spaced through each rank's sorted run.
    std::vector<T> samples;
    for (int k = 0; k < size && !items.empty(); ++k)
      samples.push_back(items[items.size() * static_cast<std::size_t>(k) / size]);
    // Rank 0 sorts the samples and picks size - 1 splitters; an item goes to the rank numbered
    // by how many splitters are not above it.
    std::vector<T> all = gather_to_root(comm, samples), splitters;
    std::sort(all.begin(), all.end(), less);
    for (int r = 1; r < size && !all.empty(); ++r)
      splitters.push_back(all[all.size() * static_cast<std::size_t>(r) / size]);
    broadcast_from_root(comm, splitters);
    std::vector<int> dest(items.size());
    for (std::size_t i = 0; i < items.size(); ++i)
      dest[i] = static_cast<int>(
          std::upper_bound(splitters.begin(), splitters.end(), items[i], less) - splitters.begin());
    items = exchange(comm, items, dest);
    std::sort(items.begin(), items.end(), less);
  }
  std::int64_t mine = static_cast<std::int64_t>(items.size()), before = 0;
  MPI_Exscan(&mine, &before, 1, MPI_INT64_T, MPI_SUM, comm);
  return rank_of(comm) == 0 ? 0 : before;
}

}  // namespace ddem
