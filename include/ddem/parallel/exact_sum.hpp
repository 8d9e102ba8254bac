#pragma once
// Sums of doubles whose result does not depend on the order of the terms, nor on how they are
// split over ranks (infrastructure). A floating-point sum reduced over ranks changes in its last
// bits with the rank count; this one is bit for bit the same on any decomposition, at the cost
// of one extra MPI_MAX.
//
// How: every term t of a component is rounded to a multiple of the quantum q = 2^(e - 96),
// where 2^e bounds |t| for every term of every rank (`bound`, the same on all ranks), and the
// multiples are added as 128-bit integers, which is exact and associative. Each term keeps
// about 96 significant bits (|t| / q < 2^96), so for up to 2^30 terms per component the sum
// fits in 127 bits and its error is below 2^30 q = 2^-66 * 2^e: far below the rounding of an
// ordinary double sum of the same terms (which loses ~2^-53 of the largest partial sum). The
// result is the integer total converted to double once (correctly rounded) and scaled by q.
#include <mpi.h>

#include <cmath>
#include <cstddef>
#include <vector>

namespace ddem {

__extension__ typedef __int128 ExactSumInteger;  // GCC/Clang extension; -Wpedantic knows it

class ExactSum {
 public:
  /// `n` components; `bound` >= every |term| that will be added, on every rank the same value
  /// (e.g. from global_max). bound = 0 means every term is zero.
  ExactSum(std::size_t n, double bound);
  /// One component per entry of `bounds`, each with its own bound (the same on every rank): a
  /// component of small terms keeps its precision next to one of large terms. kIntegerBound
  /// makes the quantum 1, so integer terms (counts) sum exactly.
  explicit ExactSum(const std::vector<double>& bounds);

  /// Adds `term` to component k. Precondition: |term| <= bound, k < n.
  void add(std::size_t k, double term) {
    // |term| <= bound < 2^e, so |scaled| < 2^96: representable, and the rounding to an integer
    // is the only inexact operation (none at all once |scaled| >= 2^53). Scaling by a power of
    // two is exact, so the product is ldexp(term, 96 - e) whenever 2^(96 - e) is a double.
    const double product =
        scale_[k] != 0 ? term * scale_[k] : std::ldexp(term, kFractionBits - exponent_[k]);
    // Rounded to the nearest integer (ties to even, as nearbyint in the default mode) by the
    // 1.5 2^52 trick, which needs no SSE4.1 and no library call; from 2^51 on it is one.
    const double scaled = std::abs(product) < 0x1p51 ? (product + 0x1.8p52) - 0x1.8p52 : product;
    // To 128 bits in two exact parts below 2^48 (a direct conversion is a slow library call):
    // scaled = high 2^48 + low, high truncated toward zero, so low has the sign of scaled.
    const long long high = static_cast<long long>(scaled * 0x1p-48);
    const double low = scaled - static_cast<double>(high) * 0x1p48;
    totals_[k] += static_cast<ExactSumInteger>(high) * (ExactSumInteger{1} << 48) +
                  static_cast<long long>(low);
  }

  /// Collective over comm: the sums over all ranks of every component, on every rank.
  std::vector<double> global(MPI_Comm comm) const;
  /// This rank's sums only (no communication).
  std::vector<double> local() const;

  /// The bound of a component of integer terms (counts): quantum 1, every sum exact.
  static constexpr double kIntegerBound = 0x1p95;
  /// Terms that can be added per component before the 128-bit total could overflow.
  static constexpr double kMaxTerms = 1073741824.0;  // 2^30

 private:
  static constexpr int kFractionBits = 96;  // bits of each term kept below its bound
  std::vector<double> to_double(const std::vector<ExactSumInteger>& totals) const;
  std::vector<int> exponent_;  // per component: bound < 2^exponent_
  std::vector<double> scale_;  // per component: 2^(96 - exponent_), or 0 if not a double
  std::vector<ExactSumInteger> totals_;
};

}  // namespace ddem
