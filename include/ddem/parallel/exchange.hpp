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
#include "ddem/parallel/messages.hpp"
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
  // Byte messages per destination: any size (exchange_bytes splits what MPI's int counts
  // cannot carry in one call).
  std::vector<std::size_t> count(size, 0);
  for (int d : dest) ++count[d];
  std::vector<std::vector<unsigned char>> out(size);
  for (int r = 0; r < size; ++r) out[r].reserve(count[r] * sizeof(T));
  for (std::size_t k = 0; k < items.size(); ++k) {
    const auto* b = reinterpret_cast<const unsigned char*>(&items[k]);
    out[dest[k]].insert(out[dest[k]].end(), b, b + sizeof(T));
  }
  const std::vector<std::vector<unsigned char>> in = exchange_bytes(comm, out);
  std::size_t total = 0;
  for (const auto& m : in) total += m.size() / sizeof(T);
  std::vector<T> recv(total);
  std::size_t at = 0;
  for (const auto& m : in) {
    if (!m.empty())
      std::memcpy(reinterpret_cast<unsigned char*>(recv.data()) + at, m.data(), m.size());
    at += m.size();
  }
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
