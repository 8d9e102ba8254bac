#pragma once
// Personalised all-to-all exchange and the id blocks of the set-up (infrastructure, no
// physics). Set-up and restart move records to the rank that needs them with these, so that no
// rank ever holds more than its share: a record goes to one rank, never to all.
#include <mpi.h>

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <string>
#include <type_traits>
#include <vector>

#include "ddem/core/particles.hpp"
#include "ddem/parallel/migration.hpp"

namespace ddem {

/// Collective: sends items[k] to rank dest[k] (dest.size() == items.size()). Returns the items
/// that arrived, by source rank, each source's in the order it listed them. T trivially
/// copyable.
template <class T>
std::vector<T> exchange(MPI_Comm comm, const std::vector<T>& items, const std::vector<int>& dest) {
  static_assert(std::is_trivially_copyable_v<T>);
  int size = 1;
  MPI_Comm_size(comm, &size);
  std::vector<int> send_counts(size, 0), recv_counts(size, 0), send_displs(size, 0),
      recv_displs(size, 0);
  for (int d : dest) ++send_counts[d];
  MPI_Alltoall(send_counts.data(), 1, MPI_INT, recv_counts.data(), 1, MPI_INT, comm);
  for (int r = 1; r < size; ++r) {
    send_displs[r] = send_displs[r - 1] + send_counts[r - 1];
    recv_displs[r] = recv_displs[r - 1] + recv_counts[r - 1];
  }
  std::vector<T> send(items.size()),
      recv(static_cast<std::size_t>(recv_displs[size - 1] + recv_counts[size - 1]));
  std::vector<int> at = send_displs;
  for (std::size_t k = 0; k < items.size(); ++k) send[at[dest[k]]++] = items[k];
  const auto bytes = [](std::vector<int> v) {
    for (int& x : v) x *= static_cast<int>(sizeof(T));
    return v;
  };
  const std::vector<int> sc = bytes(send_counts), sd = bytes(send_displs), rc = bytes(recv_counts),
                         rd = bytes(recv_displs);
  MPI_Alltoallv(send.data(), sc.data(), sd.data(), MPI_BYTE, recv.data(), rc.data(), rd.data(),
                MPI_BYTE, comm);
  return recv;
}

/// Collective: the error of the lowest rank that has one (empty: none has), on every rank. A
/// failure found by one rank reading its slice of a file is thrown by all of them, once, with
/// that rank's message.
std::string first_error(MPI_Comm comm, const std::string& error);
/// Collective: the error with the smallest `key` (a line or row of a file, say), the lowest
/// rank among equal keys, on every rank; empty if no rank has one. The error that a serial
/// reader would have met first, whichever rank found it.
std::string first_error(MPI_Comm comm, const std::string& error, std::int64_t key);

/// The set-up's blocks of ids: rank r of `size` takes [n r / size, n (r + 1) / size).
struct IdBlocks {
  std::int64_t n = 0;
  int size = 1;
  std::int64_t begin(int r) const { return n * r / size; }
  std::int64_t end(int r) const { return n * (r + 1) / size; }
  /// The rank whose block holds `id` (0 <= id < n).
  int rank_of(std::int64_t id) const {
    int r = static_cast<int>(id * size / n);
    while (r + 1 < size && begin(r + 1) <= id) ++r;
    while (r > 0 && begin(r) > id) --r;
    return r;
  }
};

/// Collective: sends every contact history and wall spring that this rank holds for the ids
/// of its block (a contact with an end in the block, a spring of a particle in it) to the
/// current owners of those particles (`p`'s owned particles, after the partition). An owner
/// gets a contact once per rank that held it for one of its ends: the returned contacts are
/// sorted by (gid_a, gid_b) with duplicates removed; springs come in arrival order.
/// O(block + owned) per rank.
TravellingHistories route_to_owners(MPI_Comm comm, const ParticleStore& p, const IdBlocks& blocks,
                                    const TravellingHistories& held);

}  // namespace ddem
