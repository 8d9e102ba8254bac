#include "ddem/parallel/exact_sum.hpp"

#include <cmath>
#include <cstring>
#include <stdexcept>
#include <string>

namespace ddem {

namespace {

constexpr int kFractionBits = 96;  // bits of each term kept below its bound

// MPI_Op: element-wise sum of ExactSumInteger values sent as 16-byte blocks.
void add_integers(void* in, void* inout, int* len, MPI_Datatype*) {
  for (int i = 0; i < *len; ++i) {
    ExactSumInteger a, b;
    std::memcpy(&a, static_cast<char*>(in) + 16 * i, 16);
    std::memcpy(&b, static_cast<char*>(inout) + 16 * i, 16);
    b += a;
    std::memcpy(static_cast<char*>(inout) + 16 * i, &b, 16);
  }
}

}  // namespace

ExactSum::ExactSum(std::size_t n, double bound) : totals_(n, 0) {
  static_assert(sizeof(ExactSumInteger) == 16);
  if (!(bound >= 0) || !std::isfinite(bound))
    throw std::invalid_argument("ExactSum: the bound must be finite and >= 0, got " +
                                std::to_string(bound));
  if (bound > 0) std::frexp(bound, &exponent_);  // bound = m 2^e, m in [0.5, 1): bound < 2^e
}

void ExactSum::add(std::size_t k, double term) {
  // |term| <= bound < 2^e, so |scaled| < 2^96: representable, and the rounding to an integer
  // is the only inexact operation (none at all once |scaled| >= 2^53).
  const double scaled = std::nearbyint(std::ldexp(term, kFractionBits - exponent_));
  totals_[k] += static_cast<ExactSumInteger>(scaled);
}

std::vector<double> ExactSum::to_double(const std::vector<ExactSumInteger>& totals) const {
  std::vector<double> out(totals.size());
  for (std::size_t k = 0; k < totals.size(); ++k)
    out[k] = std::ldexp(static_cast<double>(totals[k]), exponent_ - kFractionBits);
  return out;
}

std::vector<double> ExactSum::local() const { return to_double(totals_); }

std::vector<double> ExactSum::global(MPI_Comm comm) const {
  std::vector<ExactSumInteger> sums = totals_;
  MPI_Datatype block;
  MPI_Type_contiguous(16, MPI_BYTE, &block);
  MPI_Type_commit(&block);
  MPI_Op op;
  MPI_Op_create(&add_integers, /*commute=*/1, &op);
  MPI_Allreduce(MPI_IN_PLACE, sums.data(), static_cast<int>(sums.size()), block, op, comm);
  MPI_Op_free(&op);
  MPI_Type_free(&block);
  return to_double(sums);
}

}  // namespace ddem
