#pragma once
// Point-to-point byte messages of any size (infrastructure). MPI counts are `int`: one call
// cannot carry more than 2^31 - 1 bytes, and a count cast to int past that wraps around and
// sends garbage lengths (a bonded lattice of 2e7 particles on 2 ranks migrates several GB at
// set-up). These post a buffer as consecutive chunks of at most `chunk` bytes, all with the same
// tag; MPI's non-overtaking rule (same source, tag and communicator) matches the chunks in
// order. `chunk` is a parameter only so that tests can exercise the splitting with small data.
#include <mpi.h>

#include <cstddef>
#include <vector>

namespace ddem {

inline constexpr std::size_t kMaxMessageChunk = std::size_t{1} << 30;  // bytes

/// Posts nonblocking sends of data[0, bytes) to `peer`; appends their requests.
void post_send_bytes(MPI_Comm comm, const void* data, std::size_t bytes, int peer, int tag,
                     std::vector<MPI_Request>& requests, std::size_t chunk = kMaxMessageChunk);
/// Posts nonblocking receives into data[0, bytes) from `peer`; appends their requests.
void post_recv_bytes(MPI_Comm comm, void* data, std::size_t bytes, int peer, int tag,
                     std::vector<MPI_Request>& requests, std::size_t chunk = kMaxMessageChunk);
/// Waits for all `requests` and clears them.
void wait_all(std::vector<MPI_Request>& requests);

/// Collective: every rank sends out[r] to rank r (sizes exchanged first) and returns what each
/// rank sent it (in[r] from rank r; empty where nothing came). out.size() == comm size.
std::vector<std::vector<unsigned char>> exchange_bytes(
    MPI_Comm comm, const std::vector<std::vector<unsigned char>>& out,
    std::size_t chunk = kMaxMessageChunk);

/// Collective: root's data[0, bytes) on every rank (every rank passes the same `bytes`).
void broadcast_bytes(MPI_Comm comm, void* data, std::size_t bytes, int root,
                     std::size_t chunk = kMaxMessageChunk);

/// Collective: rank 0 receives every rank's data (its own included), concatenated in rank
/// order; the other ranks get an empty vector.
std::vector<unsigned char> gather_bytes_to_root(MPI_Comm comm, const void* data, std::size_t bytes,
                                                std::size_t chunk = kMaxMessageChunk);

}  // namespace ddem
