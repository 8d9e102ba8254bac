#include "ddem/parallel/messages.hpp"

#include <algorithm>
#include <cstring>
#include <stdexcept>

namespace ddem {

namespace {

constexpr int kGatherTag = 110;
constexpr int kExchangeTag = 104;

template <class Post>
void in_chunks(std::size_t bytes, std::size_t chunk, Post post) {
  if (chunk == 0 || chunk > kMaxMessageChunk)
    throw std::invalid_argument("message chunk must be in [1, 2^30] bytes");
  for (std::size_t at = 0; at < bytes; at += chunk)
    post(at, static_cast<int>(std::min(chunk, bytes - at)));
}

}  // namespace

void post_send_bytes(MPI_Comm comm, const void* data, std::size_t bytes, int peer, int tag,
                     std::vector<MPI_Request>& requests, std::size_t chunk) {
  const auto* base = static_cast<const unsigned char*>(data);
  in_chunks(bytes, chunk, [&](std::size_t at, int n) {
    requests.emplace_back();
    MPI_Isend(base + at, n, MPI_BYTE, peer, tag, comm, &requests.back());
  });
}

void post_recv_bytes(MPI_Comm comm, void* data, std::size_t bytes, int peer, int tag,
                     std::vector<MPI_Request>& requests, std::size_t chunk) {
  auto* base = static_cast<unsigned char*>(data);
  in_chunks(bytes, chunk, [&](std::size_t at, int n) {
    requests.emplace_back();
    MPI_Irecv(base + at, n, MPI_BYTE, peer, tag, comm, &requests.back());
  });
}

void wait_all(std::vector<MPI_Request>& requests) {
  if (!requests.empty())
    MPI_Waitall(static_cast<int>(requests.size()), requests.data(), MPI_STATUSES_IGNORE);
  requests.clear();
}

std::vector<std::vector<unsigned char>> exchange_bytes(
    MPI_Comm comm, const std::vector<std::vector<unsigned char>>& out, std::size_t chunk) {
  const int size = static_cast<int>(out.size());
  std::vector<unsigned long long> send_n(size), recv_n(size);
  for (int r = 0; r < size; ++r) send_n[r] = out[r].size();
  MPI_Alltoall(send_n.data(), 1, MPI_UNSIGNED_LONG_LONG, recv_n.data(), 1, MPI_UNSIGNED_LONG_LONG,
               comm);
  std::vector<std::vector<unsigned char>> in(size);
  std::vector<MPI_Request> requests;
  for (int r = 0; r < size; ++r) {
    in[r].resize(static_cast<std::size_t>(recv_n[r]));
    post_recv_bytes(comm, in[r].data(), in[r].size(), r, kExchangeTag, requests, chunk);
    post_send_bytes(comm, out[r].data(), out[r].size(), r, kExchangeTag, requests, chunk);
  }
  wait_all(requests);
  return in;
}

void broadcast_bytes(MPI_Comm comm, void* data, std::size_t bytes, int root, std::size_t chunk) {
  auto* base = static_cast<unsigned char*>(data);
  in_chunks(bytes, chunk,
            [&](std::size_t at, int n) { MPI_Bcast(base + at, n, MPI_BYTE, root, comm); });
}

std::vector<unsigned char> gather_bytes_to_root(MPI_Comm comm, const void* data, std::size_t bytes,
                                                std::size_t chunk) {
  int rank = 0, size = 1;
  MPI_Comm_rank(comm, &rank);
  MPI_Comm_size(comm, &size);
  unsigned long long mine = bytes;
  std::vector<unsigned long long> counts(rank == 0 ? size : 0);
  MPI_Gather(&mine, 1, MPI_UNSIGNED_LONG_LONG, counts.data(), 1, MPI_UNSIGNED_LONG_LONG, 0, comm);
  std::vector<MPI_Request> requests;
  std::vector<unsigned char> all;
  if (rank == 0) {
    std::size_t total = 0;
    for (auto c : counts) total += static_cast<std::size_t>(c);
    all.resize(total);
    std::size_t at = 0;
    for (int r = 0; r < size; ++r) {
      if (r == 0) {
        if (bytes > 0) std::memcpy(all.data(), data, bytes);
      } else {
        post_recv_bytes(comm, all.data() + at, static_cast<std::size_t>(counts[r]), r, kGatherTag,
                        requests, chunk);
      }
      at += static_cast<std::size_t>(counts[r]);
    }
  } else {
    post_send_bytes(comm, data, bytes, 0, kGatherTag, requests, chunk);
  }
  wait_all(requests);
  return all;
}

}  // namespace ddem
