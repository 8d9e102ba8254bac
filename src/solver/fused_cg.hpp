#pragma once
// A PETSc Krylov method of ddem's own: preconditioned conjugate gradients whose vector work runs
// in two caller-supplied kernels, the product fused with its inner product and the update fused
// with the preconditioner and the two inner products that follow it. PETSc's KSPCG makes the
// same iterates with a separate pass over memory (and a BLAS call) for each of its three inner
// products, two AXPYs, the preconditioner and the AYPX of every iteration; on the converged
// scheme's affine steps those passes cost more than the operator's products (docs/schemes.md).
//
// It knows no physics: the kernels say what the operator and the preconditioner are. Options,
// monitors (-ksp_monitor), the convergence test (KSPSetConvergenceTest), KSPGuess and the
// iteration limit work as for any KSP; the norm is the preconditioned residual's.
#include <petscksp.h>

#include "ddem/solver/fused_cg_kernels.hpp"

namespace ddem {

/// The type name, for KSPSetType or -<prefix>ksp_type.
inline constexpr const char* kFusedCgType = "ddemcg";

/// Registers the type with PETSc (once per process; PETSc must be initialised).
PetscErrorCode register_fused_cg();

/// For the next solve only: also q2 = A p2 (n local values each, valid until the solve ends),
/// in the same pass as the initial residual's product when the kernels have multiply_pair and
/// the initial guess is nonzero, else by multiply; done before the first convergence test.
PetscErrorCode fused_cg_set_companion(KSP ksp, const double* p2, double* q2);

/// The kernels a KSP of type ddemcg solves with; they must outlive its solves. A solve without
/// them fails with PETSc's error PETSC_ERR_ORDER.
PetscErrorCode fused_cg_set_kernels(KSP ksp, const FusedCgKernels* kernels);

}  // namespace ddem
