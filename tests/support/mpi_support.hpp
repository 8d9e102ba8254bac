#pragma once
// MPI helpers for the tests: rank and size of a communicator, and gathering every rank's values
// on rank 0.
#include <mpi.h>

#include <type_traits>
#include <vector>

namespace ddem::test {

inline int rank_of(MPI_Comm comm = MPI_COMM_WORLD) {
  int r = 0;
  MPI_Comm_rank(comm, &r);
  return r;
}

inline int size_of(MPI_Comm comm = MPI_COMM_WORLD) {
  int s = 1;
  MPI_Comm_size(comm, &s);
  return s;
}

/// Every rank's `mine`, concatenated in rank order, on rank 0 of comm (empty on the others).
/// Raw bytes travel: the values arrive bit for bit.
template <class T>
std::vector<T> gather_on_root(const std::vector<T>& mine, MPI_Comm comm) {
  static_assert(std::is_trivially_copyable_v<T>);
  const int size = size_of(comm), rank = rank_of(comm);
  const int n = static_cast<int>(mine.size() * sizeof(T));
  std::vector<int> counts(size), displs(size, 0);
  MPI_Gather(&n, 1, MPI_INT, counts.data(), 1, MPI_INT, 0, comm);
  for (int r = 1; r < size; ++r) displs[r] = displs[r - 1] + counts[r - 1];
  std::vector<T> all(rank == 0 ? (displs[size - 1] + counts[size - 1]) / sizeof(T) : 0);
  MPI_Gatherv(mine.data(), n, MPI_BYTE, all.data(), counts.data(), displs.data(), MPI_BYTE, 0,
              comm);
  return all;
}

}  // namespace ddem::test
