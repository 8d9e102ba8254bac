// The fused conjugate gradient method (fused_cg.hpp), registered as a PETSc KSP type. The
// implementation interface of a Krylov method (ops, work vectors, the iteration counters) is in
// PETSc's private header; everything else goes through the public API.
#include "solver/fused_cg.hpp"

#include <petsc/private/kspimpl.h>

#include <cmath>

namespace ddem {

namespace {

struct FusedCgData {
  const FusedCgKernels* kernels = nullptr;
  const double* companion = nullptr;  // fused_cg_set_companion's p2 and q2, for one solve
  double* companion_image = nullptr;
};

// The arrays of the method's vectors, held only between the calls that hand control back to
// PETSc (monitors and the convergence test may read the vectors).
struct Arrays {
  Vec x_vec, b_vec, r_vec, z_vec, p_vec, q_vec;
  PetscScalar *x = nullptr, *r = nullptr, *z = nullptr, *p = nullptr, *q = nullptr;
  const PetscScalar* b = nullptr;

  PetscErrorCode get() {
    PetscCall(VecGetArray(x_vec, &x));
    PetscCall(VecGetArrayRead(b_vec, &b));
    PetscCall(VecGetArray(r_vec, &r));
    PetscCall(VecGetArray(z_vec, &z));
    PetscCall(VecGetArray(p_vec, &p));
    PetscCall(VecGetArray(q_vec, &q));
    return 0;
  }
  PetscErrorCode restore() {
    PetscCall(VecRestoreArray(q_vec, &q));
    PetscCall(VecRestoreArray(p_vec, &p));
    PetscCall(VecRestoreArray(z_vec, &z));
    PetscCall(VecRestoreArray(r_vec, &r));
    PetscCall(VecRestoreArrayRead(b_vec, &b));
    PetscCall(VecRestoreArray(x_vec, &x));
    return 0;
  }
};

// Logs, monitors and tests the norm of iteration `it`, with the arrays given back to PETSc.
PetscErrorCode report(KSP ksp, Arrays& a, PetscInt it, PetscReal norm) {
  PetscCall(a.restore());
  ksp->its = it;
  ksp->rnorm = norm;
  PetscCall(KSPLogResidualHistory(ksp, norm));
  PetscCall(KSPMonitor(ksp, it, norm));
  if (std::isnan(norm) || std::isinf(norm))
    ksp->reason = KSP_DIVERGED_NANORINF;
  else
    PetscCall((*ksp->converged)(ksp, it, norm, &ksp->reason, ksp->cnvP));
  return a.get();
}

PetscErrorCode sum_over_ranks(KSP ksp, double* values, int count) {
  PetscCallMPI(MPI_Allreduce(MPI_IN_PLACE, values, count, MPI_DOUBLE, MPI_SUM,
                             PetscObjectComm(reinterpret_cast<PetscObject>(ksp))));
  return 0;
}

PetscErrorCode solve_fused_cg(KSP ksp) {
  auto* data = static_cast<FusedCgData*>(ksp->data);
  PetscCheck(data->kernels, PetscObjectComm(reinterpret_cast<PetscObject>(ksp)), PETSC_ERR_ORDER,
             "KSP type %s solves with ddem's kernels: call fused_cg_set_kernels first",
             kFusedCgType);
  const FusedCgKernels& k = *data->kernels;
  Arrays a{ksp->vec_sol, ksp->vec_rhs, ksp->work[0], ksp->work[1], ksp->work[2], ksp->work[3]};
  PetscInt n = 0;
  PetscCall(VecGetLocalSize(a.x_vec, &n));
  PetscCall(a.get());
  // r = b - A x (x = 0: r = b), z = M^-1 r.
  for (PetscInt i = 0; i < n; ++i) a.r[i] = a.b[i];
  double sums[2] = {0.0, 0.0};  // r.z, z.z
  const double* companion = data->companion;
  double* companion_image = data->companion_image;
  data->companion = nullptr;
  data->companion_image = nullptr;
  if (!ksp->guess_zero) {
    if (companion && k.multiply_pair)
      k.multiply_pair(a.x, a.q, companion, companion_image);
    else
      k.multiply(a.x, a.q);
    k.update(1.0, nullptr, a.q, nullptr, a.r, a.z, sums);
  } else {
    for (PetscInt i = 0; i < n; ++i) a.x[i] = 0.0;
    k.update(0.0, nullptr, nullptr, nullptr, a.r, a.z, sums);
  }
  if (companion && (ksp->guess_zero || !k.multiply_pair)) k.multiply(companion, companion_image);
  PetscCall(sum_over_ranks(ksp, sums, 2));
  ksp->reason = KSP_CONVERGED_ITERATING;
  PetscCall(report(ksp, a, 0, std::sqrt(sums[1])));
  double gamma = sums[0];
  for (PetscInt i = 0; i < n; ++i) a.p[i] = a.z[i];
  for (PetscInt it = 1; !ksp->reason; ++it) {
    if (it > ksp->max_it) {
      ksp->reason = KSP_DIVERGED_ITS;
      break;
    }
    double pq = k.multiply(a.p, a.q);
    PetscCall(sum_over_ranks(ksp, &pq, 1));
    if (!(pq > 0.0)) {  // an operator that is not positive definite, or NaN
      ksp->reason = std::isnan(pq) ? KSP_DIVERGED_NANORINF : KSP_DIVERGED_INDEFINITE_MAT;
      break;
    }
    const double alpha = gamma / pq;
    sums[0] = sums[1] = 0.0;
    k.update(alpha, a.p, a.q, a.x, a.r, a.z, sums);
    PetscCall(sum_over_ranks(ksp, sums, 2));
    PetscCall(report(ksp, a, it, std::sqrt(sums[1])));
    if (ksp->reason) break;
    if (!(sums[0] > 0.0)) {  // r.z = r.(M^-1 r): a preconditioner that is not definite
      ksp->reason = KSP_DIVERGED_INDEFINITE_PC;
      break;
    }
    const double beta = sums[0] / gamma;
    gamma = sums[0];
    for (PetscInt i = 0; i < n; ++i) a.p[i] = a.z[i] + beta * a.p[i];
  }
  return a.restore();
}

PetscErrorCode set_up_fused_cg(KSP ksp) { return KSPSetWorkVecs(ksp, 4); }

PetscErrorCode view_fused_cg(KSP, PetscViewer viewer) {
  PetscBool ascii = PETSC_FALSE;
  PetscCall(
      PetscObjectTypeCompare(reinterpret_cast<PetscObject>(viewer), PETSCVIEWERASCII, &ascii));
  if (ascii)
    PetscCall(PetscViewerASCIIPrintf(
        viewer,
        "  conjugate gradients with the product, the preconditioner and the inner "
        "products in ddem's fused kernels (the PC object is not applied)\n"));
  return 0;
}

PetscErrorCode create_fused_cg(KSP ksp) {
  FusedCgData* data = nullptr;
  PetscCall(PetscNew(&data));
  ksp->data = data;
  PetscCall(KSPSetSupportedNorm(ksp, KSP_NORM_PRECONDITIONED, PC_LEFT, 3));
  ksp->ops->setup = set_up_fused_cg;
  ksp->ops->solve = solve_fused_cg;
  ksp->ops->destroy = KSPDestroyDefault;  // frees the work vectors and data
  ksp->ops->view = view_fused_cg;
  ksp->ops->buildsolution = KSPBuildSolutionDefault;
  ksp->ops->buildresidual = KSPBuildResidualDefault;
  return 0;
}

}  // namespace

PetscErrorCode register_fused_cg() {
  static bool registered = false;
  if (!registered) PetscCall(KSPRegister(kFusedCgType, create_fused_cg));
  registered = true;
  return 0;
}

PetscErrorCode fused_cg_set_companion(KSP ksp, const double* p2, double* q2) {
  PetscBool same = PETSC_FALSE;
  PetscCall(PetscObjectTypeCompare(reinterpret_cast<PetscObject>(ksp), kFusedCgType, &same));
  PetscCheck(same, PetscObjectComm(reinterpret_cast<PetscObject>(ksp)), PETSC_ERR_ARG_WRONG,
             "fused_cg_set_companion: the KSP is not of type %s", kFusedCgType);
  auto* data = static_cast<FusedCgData*>(ksp->data);
  data->companion = p2;
  data->companion_image = q2;
  return 0;
}

PetscErrorCode fused_cg_set_kernels(KSP ksp, const FusedCgKernels* kernels) {
  PetscBool same = PETSC_FALSE;
  PetscCall(PetscObjectTypeCompare(reinterpret_cast<PetscObject>(ksp), kFusedCgType, &same));
  PetscCheck(same, PetscObjectComm(reinterpret_cast<PetscObject>(ksp)), PETSC_ERR_ARG_WRONG,
             "fused_cg_set_kernels: the KSP is not of type %s", kFusedCgType);
  static_cast<FusedCgData*>(ksp->data)->kernels = kernels;
  return 0;
}

}  // namespace ddem
