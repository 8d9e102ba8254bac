#include "ddem/solver/strain_solver.hpp"

#include <petscsnes.h>

#include <stdexcept>

namespace ddem {

namespace {

void check(PetscErrorCode ierr, const char* what) {
  if (ierr != 0)
    throw std::runtime_error(std::string("PETSc error ") + std::to_string(static_cast<int>(ierr)) +
                             " in " + what);
}

}  // namespace

struct StrainSolver::Impl {
  MPI_Comm comm;
  std::string prefix;
  SNES snes = nullptr;
  Mat jacobian = nullptr;
  Vec x = nullptr, r = nullptr;
  std::size_t n = static_cast<std::size_t>(-1);
  const Residual* residual = nullptr;
  int evals = 0;

  static PetscErrorCode form_function(SNES, Vec xv, Vec fv, void* ctx) {
    auto* self = static_cast<Impl*>(ctx);
    const PetscScalar* xa = nullptr;
    PetscScalar* fa = nullptr;
    PetscCall(VecGetArrayRead(xv, &xa));
    PetscCall(VecGetArray(fv, &fa));
    (*self->residual)(xa, fa);
    ++self->evals;
    PetscCall(VecRestoreArray(fv, &fa));
    PetscCall(VecRestoreArrayRead(xv, &xa));
    return 0;
  }

  void destroy() {
    if (jacobian) MatDestroy(&jacobian);
    if (x) VecDestroy(&x);
    if (r) VecDestroy(&r);
    if (snes) SNESDestroy(&snes);
  }

  // (Re)creates the SNES and vectors for n local unknowns (n changes with migration).
  void setup(std::size_t n_local) {
    if (n_local == n && snes) return;
    destroy();
    n = n_local;
    check(SNESCreate(comm, &snes), "SNESCreate");
    check(SNESSetOptionsPrefix(snes, prefix.c_str()), "SNESSetOptionsPrefix");
    check(VecCreateMPI(comm, static_cast<PetscInt>(n), PETSC_DETERMINE, &x), "VecCreateMPI");
    check(VecDuplicate(x, &r), "VecDuplicate");
    check(SNESSetFunction(snes, r, &Impl::form_function, this), "SNESSetFunction");
    check(SNESSetType(snes, SNESNEWTONLS), "SNESSetType");
    check(MatCreateSNESMF(snes, &jacobian), "MatCreateSNESMF");
    check(SNESSetJacobian(snes, jacobian, jacobian, MatMFFDComputeJacobian, nullptr),
          "SNESSetJacobian");
    KSP ksp;
    PC pc;
    check(SNESGetKSP(snes, &ksp), "SNESGetKSP");
    check(KSPSetType(ksp, KSPGMRES), "KSPSetType");
    check(KSPGetPC(ksp, &pc), "KSPGetPC");
    check(PCSetType(pc, PCNONE), "PCSetType");
    check(SNESSetTolerances(snes, 1e-14, 1e-10, 0.0, 50, 10000), "SNESSetTolerances");
    check(SNESSetFromOptions(snes), "SNESSetFromOptions");
  }
};

StrainSolver::StrainSolver(MPI_Comm comm, std::string prefix) : impl_(new Impl) {
  PetscBool initialised = PETSC_FALSE;
  PetscInitialized(&initialised);
  if (!initialised) {
    delete impl_;
    throw std::runtime_error(
        "the converged scheme needs PETSc: the program must call PetscInitialize first");
  }
  impl_->comm = comm;
  impl_->prefix = std::move(prefix);
}

StrainSolver::~StrainSolver() {
  impl_->destroy();
  delete impl_;
}

StrainSolver::Result StrainSolver::solve(std::size_t n, double* eps, const Residual& residual) {
  impl_->setup(n);
  impl_->residual = &residual;
  impl_->evals = 0;
  PetscScalar* xa = nullptr;
  check(VecGetArray(impl_->x, &xa), "VecGetArray");
  for (std::size_t k = 0; k < n; ++k) xa[k] = eps[k];
  check(VecRestoreArray(impl_->x, &xa), "VecRestoreArray");
  check(SNESSolve(impl_->snes, nullptr, impl_->x), "SNESSolve");

  Result res;
  SNESConvergedReason reason;
  check(SNESGetConvergedReason(impl_->snes, &reason), "SNESGetConvergedReason");
  res.converged = reason > 0;
  res.reason = SNESConvergedReasons[reason];
  PetscInt its = 0, lits = 0;
  check(SNESGetIterationNumber(impl_->snes, &its), "SNESGetIterationNumber");
  check(SNESGetLinearSolveIterations(impl_->snes, &lits), "SNESGetLinearSolveIterations");
  res.iterations = static_cast<int>(its);
  res.linear_iterations = static_cast<int>(lits);
  res.function_evals = impl_->evals;
  PetscReal fnorm = 0;
  Vec f = nullptr;
  check(SNESGetFunction(impl_->snes, &f, nullptr, nullptr), "SNESGetFunction");
  check(VecNorm(f, NORM_2, &fnorm), "VecNorm");
  res.residual_norm = static_cast<double>(fnorm);
  const PetscScalar* sol = nullptr;
  check(VecGetArrayRead(impl_->x, &sol), "VecGetArrayRead");
  for (std::size_t k = 0; k < n; ++k) eps[k] = sol[k];
  check(VecRestoreArrayRead(impl_->x, &sol), "VecRestoreArrayRead");
  impl_->residual = nullptr;
  return res;
}

std::string StrainSolver::type() const {
  if (!impl_->snes) return "newtonls";
  SNESType t;
  SNESGetType(impl_->snes, &t);
  return t ? t : "";
}

}  // namespace ddem
