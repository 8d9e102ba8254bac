#include "ddem/analysis/spectrum.hpp"

#include <cmath>

#include "ddem/parallel/collective.hpp"

namespace ddem {

ExtremeEigenvalues extreme_eigenvalues(MPI_Comm comm, const LinearMap& apply,
                                       const std::vector<double>& start, int max_iterations,
                                       double tolerance) {
  const std::size_t n = start.size();
  auto dot = [&](const std::vector<double>& a, const std::vector<double>& b) {
    double local = 0;
    for (std::size_t k = 0; k < n; ++k) local += a[k] * b[k];
    return global_sum(comm, local);
  };
  ExtremeEigenvalues out;
  std::vector<double> w(n);
  auto power = [&](double shift, std::vector<double> x, bool& ok) {
    double norm_x = std::sqrt(dot(x, x));
    for (auto& e : x) e /= norm_x;
    double lambda = 0, previous = 0;
    ok = false;
    for (int it = 0; it < max_iterations; ++it) {
      apply(x, w);
      for (std::size_t k = 0; k < n; ++k) w[k] -= shift * x[k];
      lambda = dot(x, w);  // Rayleigh quotient, |x| = 1
      ++out.iterations;
      const double nw = std::sqrt(dot(w, w));
      if (nw == 0) break;
      for (std::size_t k = 0; k < n; ++k) x[k] = w[k] / nw;
      if (it > 10 && std::abs(lambda - previous) <= tolerance * std::abs(lambda)) {
        ok = true;
        break;
      }
      previous = lambda;
    }
    return lambda;
  };
  bool ok1 = false, ok2 = false;
  out.dominant = power(0.0, start, ok1);
  out.other_end = power(out.dominant, start, ok2) + out.dominant;
  out.converged = ok1 && ok2;
  return out;
}

}  // namespace ddem
