// Byte messages of any size: the chunked point-to-point posts, the all-to-all exchange, the
// broadcast and the gather deliver every byte in order whatever the chunk size. The real limit
// (2^31 bytes per MPI call) needs gigabytes to reach; small chunks (3, 5, 7 bytes, sizes that
// are not multiples of them, empty messages) exercise the same splitting.
#include <gtest/gtest.h>
#include <mpi.h>

#include <cstdint>
#include <stdexcept>
#include <vector>

#include "ddem/parallel/collective.hpp"
#include "ddem/parallel/messages.hpp"
#include "mpi_support.hpp"

namespace {

using ddem::test::rank_of;
using ddem::test::size_of;

unsigned char byte_of(int from, int to, std::size_t k) {
  return static_cast<unsigned char>((from * 31 + to * 17 + k * 13) & 0xff);
}

std::size_t length_of(int from, int to) {
  return static_cast<std::size_t>((from * 5 + to * 3) % 23);
}

TEST(Messages, ExchangeDeliversEveryByteInOrderForAnyChunk) {
  const int rank = rank_of(), size = size_of();
  for (std::size_t chunk :
       {std::size_t{1}, std::size_t{3}, std::size_t{7}, ddem::kMaxMessageChunk}) {
    std::vector<std::vector<unsigned char>> out(size);
    for (int to = 0; to < size; ++to)
      for (std::size_t k = 0; k < length_of(rank, to); ++k) out[to].push_back(byte_of(rank, to, k));
    const auto in = ddem::exchange_bytes(MPI_COMM_WORLD, out, chunk);
    ASSERT_EQ(static_cast<int>(in.size()), size);
    for (int from = 0; from < size; ++from) {
      ASSERT_EQ(in[from].size(), length_of(from, rank)) << "chunk " << chunk;
      for (std::size_t k = 0; k < in[from].size(); ++k)
        EXPECT_EQ(in[from][k], byte_of(from, rank, k)) << "chunk " << chunk << " byte " << k;
    }
  }
}

TEST(Messages, BroadcastAndGatherInChunks) {
  const int rank = rank_of(), size = size_of();
  std::vector<unsigned char> data(41);
  for (std::size_t k = 0; k < data.size(); ++k)
    data[k] = rank == 0 ? byte_of(0, 9, k) : static_cast<unsigned char>(0);
  ddem::broadcast_bytes(MPI_COMM_WORLD, data.data(), data.size(), 0, 5);
  for (std::size_t k = 0; k < data.size(); ++k) EXPECT_EQ(data[k], byte_of(0, 9, k));

  std::vector<unsigned char> mine(length_of(rank, 0));
  for (std::size_t k = 0; k < mine.size(); ++k) mine[k] = byte_of(rank, 0, k);
  const auto all = ddem::gather_bytes_to_root(MPI_COMM_WORLD, mine.data(), mine.size(), 3);
  if (rank != 0) {
    EXPECT_TRUE(all.empty());
    return;
  }
  std::size_t at = 0;
  for (int from = 0; from < size; ++from)
    for (std::size_t k = 0; k < length_of(from, 0); ++k, ++at) {
      ASSERT_LT(at, all.size());
      EXPECT_EQ(all[at], byte_of(from, 0, k)) << "from " << from;
    }
  EXPECT_EQ(at, all.size());
}

TEST(Messages, TypedGatherAndBroadcastKeepTheValues) {
  const int rank = rank_of(), size = size_of();
  std::vector<std::int64_t> mine(static_cast<std::size_t>(rank + 1), 1000 + rank);
  const auto all = ddem::gather_to_root(MPI_COMM_WORLD, mine);
  std::vector<std::int64_t> shared = all;
  ddem::broadcast_from_root(MPI_COMM_WORLD, shared);
  ASSERT_EQ(shared.size(), static_cast<std::size_t>(size * (size + 1) / 2));
  std::size_t at = 0;
  for (int r = 0; r < size; ++r)
    for (int k = 0; k <= r; ++k) EXPECT_EQ(shared[at++], 1000 + r);
}

TEST(Messages, ChunkOutOfRangeIsRefused) {
  std::vector<MPI_Request> requests;
  unsigned char b = 0;
  EXPECT_THROW(ddem::post_send_bytes(MPI_COMM_WORLD, &b, 1, 0, 1, requests, 0),
               std::invalid_argument);
  EXPECT_TRUE(requests.empty());
}

}  // namespace
