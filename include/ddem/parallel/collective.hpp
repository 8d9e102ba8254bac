#pragma once
// Small named collectives (infrastructure). Physics code reduces through these, never through
// MPI calls of its own (ExaMiniMD's Comm::reduce_float is the model): each says what every rank
// holds afterwards.
#include <mpi.h>

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <vector>

#include "ddem/core/vec3.hpp"
#include "ddem/parallel/messages.hpp"

namespace ddem {

/// This rank's number in comm.
inline int rank_of(MPI_Comm comm) {
  int rank = 0;
  MPI_Comm_rank(comm, &rank);
  return rank;
}

/// The number of ranks in comm.
inline int size_of(MPI_Comm comm) {
  int size = 1;
  MPI_Comm_size(comm, &size);
  return size;
}

/// Post: every rank holds the sum over ranks of `value`.
inline double global_sum(MPI_Comm comm, double value) {
  double out = 0;
  MPI_Allreduce(&value, &out, 1, MPI_DOUBLE, MPI_SUM, comm);
  return out;
}

/// Post: every rank holds the maximum over ranks of `value`.
inline double global_max(MPI_Comm comm, double value) {
  double out = 0;
  MPI_Allreduce(&value, &out, 1, MPI_DOUBLE, MPI_MAX, comm);
  return out;
}

/// Post: every entry of values[0, n) holds its sum over ranks (one message). On one rank
/// nothing is sent.
inline void global_sum_in_place(MPI_Comm comm, double* values, std::size_t n) {
  if (size_of(comm) > 1)
    MPI_Allreduce(MPI_IN_PLACE, values, static_cast<int>(n), MPI_DOUBLE, MPI_SUM, comm);
}

/// Post: every entry of values[0, n) holds its maximum over ranks (one message).
inline void global_max_in_place(MPI_Comm comm, double* values, std::size_t n) {
  MPI_Allreduce(MPI_IN_PLACE, values, static_cast<int>(n), MPI_DOUBLE, MPI_MAX, comm);
}

/// The largest `value` over ranks and the lowest rank holding it (MPI_MAXLOC).
struct RankedValue {
  double value;
  int rank;
};
inline RankedValue global_maxloc(MPI_Comm comm, double value) {
  const int rank = rank_of(comm);
  RankedValue mine{value, rank}, out{value, rank};
  MPI_Allreduce(&mine, &out, 1, MPI_DOUBLE_INT, MPI_MAXLOC, comm);
  return out;
}

/// Post: every rank holds `root`'s values[0, n).
inline void broadcast(MPI_Comm comm, std::int64_t* values, int n, int root) {
  MPI_Bcast(values, n, MPI_INT64_T, root, comm);
}

/// Post: every rank holds all ranks' `mine`, concatenated in rank order (each rank the same
/// count).
template <class T>
std::vector<T> all_gather_equal(MPI_Comm comm, const std::vector<T>& mine) {
  std::vector<T> all(mine.size() * static_cast<std::size_t>(size_of(comm)));
  if (all.size() * sizeof(T) > static_cast<std::size_t>(INT32_MAX))
    throw std::length_error("all_gather_equal: more than 2^31 bytes gathered");
  const int bytes = static_cast<int>(mine.size() * sizeof(T));
  MPI_Allgather(mine.data(), bytes, MPI_BYTE, all.data(), bytes, MPI_BYTE, comm);
  return all;
}

/// Post: every rank holds all ranks' `mine`, concatenated in rank order (counts may differ).
inline std::vector<std::int64_t> all_gather_varying(MPI_Comm comm,
                                                    const std::vector<std::int64_t>& mine) {
  const int size = size_of(comm);
  int n_local = static_cast<int>(mine.size());
  std::vector<int> counts(size), displs(size, 0);
  if (mine.size() > static_cast<std::size_t>(INT32_MAX / size))
    throw std::length_error("all_gather_varying: too many values for one MPI_Allgatherv");
  MPI_Allgather(&n_local, 1, MPI_INT, counts.data(), 1, MPI_INT, comm);
  for (int r = 1; r < size; ++r) displs[r] = displs[r - 1] + counts[r - 1];
  std::vector<std::int64_t> all(static_cast<std::size_t>(displs[size - 1] + counts[size - 1]));
  MPI_Allgatherv(mine.data(), n_local, MPI_INT64_T, all.data(), counts.data(), displs.data(),
                 MPI_INT64_T, comm);
  return all;
}

/// Post: rank 0 holds all ranks' `mine`, concatenated in rank order (counts may differ); the
/// other ranks get an empty vector. T must be trivially copyable.
template <class T>
std::vector<T> gather_to_root(MPI_Comm comm, const std::vector<T>& mine) {
  static_assert(std::is_trivially_copyable_v<T>);
  const std::vector<unsigned char> bytes =
      gather_bytes_to_root(comm, mine.data(), mine.size() * sizeof(T));
  std::vector<T> all(bytes.size() / sizeof(T));
  if (!bytes.empty()) std::memcpy(all.data(), bytes.data(), bytes.size());
  return all;
}

/// Post: every rank holds rank 0's `values` (resized to rank 0's size). T trivially copyable.
template <class T>
void broadcast_from_root(MPI_Comm comm, std::vector<T>& values) {
  static_assert(std::is_trivially_copyable_v<T>);
  unsigned long long n = values.size();
  MPI_Bcast(&n, 1, MPI_UNSIGNED_LONG_LONG, 0, comm);
  values.resize(static_cast<std::size_t>(n));
  broadcast_bytes(comm, values.data(), values.size() * sizeof(T), 0);
}

/// Post: every entry of values[0, n) holds its sum over ranks (exact integer sums).
inline void global_sum_in_place(MPI_Comm comm, std::int64_t* values, std::size_t n) {
  if (size_of(comm) > 1)
    MPI_Allreduce(MPI_IN_PLACE, values, static_cast<int>(n), MPI_INT64_T, MPI_SUM, comm);
}

/// Rank 0 decides, every rank learns the outcome: returns rank 0's `error` on every rank (an
/// empty string means success). Lets a failure seen by rank 0 alone (a file it writes, say) be
/// thrown on every rank, so that no rank is left waiting in a later collective call.
inline std::string broadcast_error(MPI_Comm comm, std::string error) {
  unsigned long length = error.size();
  MPI_Bcast(&length, 1, MPI_UNSIGNED_LONG, 0, comm);
  error.resize(length);
  if (length > 0) MPI_Bcast(error.data(), static_cast<int>(length), MPI_CHAR, 0, comm);
  return error;
}

/// Post: every rank holds the minimum over ranks of `value`.
inline double global_min(MPI_Comm comm, double value) {
  double out = 0;
  MPI_Allreduce(&value, &out, 1, MPI_DOUBLE, MPI_MIN, comm);
  return out;
}

}  // namespace ddem
