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

#include <cstddef>
#include <vector>

namespace ddem {

__extension__ typedef __int128 ExactSumInteger;  // GCC/Clang extension; -Wpedantic knows it

class ExactSum {
 public:
  /// `n` components; `bound` >= every |term| that will be added, on every rank the same value
  /// (e.g. from global_max). bound = 0 means every term is zero.
  ExactSum(std::size_t n, double bound);

  /// Adds `term` to component k. Precondition: |term| <= bound, k < n.
  void add(std::size_t k, double term);

  /// Collective over comm: the sums over all ranks of every component, on every rank.
  std::vector<double> global(MPI_Comm comm) const;
  /// This rank's sums only (no communication).
  std::vector<double> local() const;

  /// Terms that can be added per component before the 128-bit total could overflow.
  static constexpr double kMaxTerms = 1073741824.0;  // 2^30

 private:
  std::vector<double> to_double(const std::vector<ExactSumInteger>& totals) const;
  int exponent_ = 0;  // bound < 2^exponent_
  std::vector<ExactSumInteger> totals_;
};

}  // namespace ddem
