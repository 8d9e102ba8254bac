#include "ddem/parallel/exact_sum.hpp"

#include <cmath>
#include <cstring>
#include <stdexcept>
#include <string>

namespace ddem {

namespace {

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

ExactSum::ExactSum(std::size_t n, double bound) : ExactSum(std::vector<double>(n, bound)) {}

ExactSum::ExactSum(const std::vector<double>& bounds)
    : exponent_(bounds.size(), 0), scale_(bounds.size(), 0.0), totals_(bounds.size(), 0) {
  static_assert(sizeof(ExactSumInteger) == 16);
  for (std::size_t k = 0; k < bounds.size(); ++k) {
    const double bound = bounds[k];
    if (!(bound >= 0) || !std::isfinite(bound))
      throw std::invalid_argument("ExactSum: the bound must be finite and >= 0, got " +
                                  std::to_string(bound));
    if (bound > 0) std::frexp(bound, &exponent_[k]);  // bound = m 2^e, m in [0.5, 1): < 2^e
    const int shift = kFractionBits - exponent_[k];
    if (shift > -1022 && shift < 1024) scale_[k] = std::ldexp(1.0, shift);
  }
}

std::vector<double> ExactSum::to_double(const std::vector<ExactSumInteger>& totals) const {
  std::vector<double> out(totals.size());
  for (std::size_t k = 0; k < totals.size(); ++k)
    out[k] = std::ldexp(static_cast<double>(totals[k]), exponent_[k] - kFractionBits);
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
