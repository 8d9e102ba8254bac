// ExactSum: the same bits whatever the order of the terms and however they are spread over
// ranks, and the exact (correctly rounded) value where an ordinary double sum loses it.
#include <gtest/gtest.h>
#include <mpi.h>

#include <cmath>
#include <cstdint>
#include <vector>

#include "ddem/parallel/exact_sum.hpp"
#include "mpi_support.hpp"

namespace {

using ddem::ExactSum;
using ddem::test::rank_of;
using ddem::test::size_of;

// Deterministic terms of widely different magnitudes and both signs, every one a multiple of
// 2^-60 times a power-of-two scale below 2^e, so the exact total is known as an integer.
std::vector<double> terms(int n) {
  std::vector<double> t;
  std::uint64_t s = 7;
  for (int i = 0; i < n; ++i) {
    s = s * 6364136223846793005ULL + 1442695040888963407ULL;
    const double mantissa = static_cast<double>(static_cast<std::int64_t>(s >> 20) - (1LL << 43));
    t.push_back(std::ldexp(mantissa, -60 + static_cast<int>(s % 40)));  // |t| < 2^23
  }
  return t;
}

std::vector<double> sum_of_my_share(const std::vector<double>& t, MPI_Comm comm, bool reversed,
                                    double bound) {
  ExactSum sum(2, bound);
  const int r = rank_of(comm), n = size_of(comm);
  for (std::size_t q = 0; q < t.size(); ++q) {
    const std::size_t i = reversed ? t.size() - 1 - q : q;
    if (static_cast<int>(i % static_cast<std::size_t>(n)) != r) continue;
    sum.add(0, t[i]);
    sum.add(1, -0.5 * t[i]);
  }
  return sum.global(comm);
}

TEST(ExactSum, SameBitsOnAnyRanksAndInAnyOrder) {
  const std::vector<double> t = terms(5000);
  const double bound = 0x1p23;
  const std::vector<double> world = sum_of_my_share(t, MPI_COMM_WORLD, false, bound);
  const std::vector<double> world_reversed = sum_of_my_share(t, MPI_COMM_WORLD, true, bound);
  const std::vector<double> self = sum_of_my_share(t, MPI_COMM_SELF, false, bound);
  EXPECT_EQ(world, self) << "on " << size_of(MPI_COMM_WORLD) << " ranks";
  EXPECT_EQ(world_reversed, self);
  // Every term is a multiple of 2^-60 within the 96 bits below 2^23: the total is exact.
  ddem::ExactSumInteger exact = 0;
  for (double v : t) exact += static_cast<ddem::ExactSumInteger>(std::ldexp(v, 60));
  EXPECT_EQ(self[0], std::ldexp(static_cast<double>(exact), -60));
  EXPECT_EQ(self[1], -0.5 * self[0]);
}

TEST(ExactSum, KeepsWhatADoubleSumCancelsAway) {
  // 1e16 + 1 - 1e16 is 0 in double arithmetic from left to right; the exact sum is 1.
  ExactSum sum(1, 1e16);
  const int r = rank_of(MPI_COMM_WORLD), n = size_of(MPI_COMM_WORLD);
  const double t[3] = {1e16, 1.0, -1e16};
  for (int i = 0; i < 3; ++i)
    if (i % n == r) sum.add(0, t[i]);
  EXPECT_EQ(sum.global(MPI_COMM_WORLD)[0], 1.0);
}

TEST(ExactSum, ZeroBoundAndBadBounds) {
  ExactSum zero(3, 0.0);
  zero.add(1, 0.0);
  EXPECT_EQ(zero.global(MPI_COMM_WORLD), (std::vector<double>{0, 0, 0}));
  EXPECT_THROW(ExactSum(1, -1.0), std::invalid_argument);
  EXPECT_THROW(ExactSum(1, NAN), std::invalid_argument);
  EXPECT_THROW(ExactSum(1, INFINITY), std::invalid_argument);
}

}  // namespace
