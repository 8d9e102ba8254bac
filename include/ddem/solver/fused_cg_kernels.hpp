#pragma once
// The two kernels of ddem's fused conjugate gradient method (src/solver/fused_cg.hpp, a PETSc
// KSP type), on the arrays of one rank's rows. Free of PETSc headers, so that the strain solver's
// interface can take them.
#include <functional>

namespace ddem {

struct FusedCgKernels {
  /// q = A p (collective: it may exchange ghost values); returns this rank's part of p.q.
  std::function<double(const double* p, double* q)> multiply;
  /// r -= alpha q (skipped if q is null), x += alpha p (skipped if x is null), then z = M^-1 r
  /// with the new r; adds this rank's parts of r.z and z.z to sums[0] and sums[1]. Local.
  std::function<void(double alpha, const double* p, const double* q, double* x, double* r,
                     double* z, double* sums)>
      update;
  /// Optional: q = A p and q2 = A p2 in one pass (collective); returns this rank's p.q. Used
  /// for a companion product (fused_cg_set_companion) at the initial residual.
  std::function<double(const double* p, double* q, const double* p2, double* q2)> multiply_pair;
};

}  // namespace ddem
