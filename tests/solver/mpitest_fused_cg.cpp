// ddem's fused CG (src/solver/fused_cg.hpp) against PETSc's KSPCG on the same operator and
// preconditioner: the same iterates to round-off, the same iteration count and reason; the
// iteration limit, an indefinite operator, a nonzero initial guess and the monitors.
#include <gtest/gtest.h>
#include <mpi.h>
#include <petscksp.h>

#include <cmath>
#include <vector>

#include "solver/fused_cg.hpp"

namespace {

// A = diag(d) + c u u^T, SPD for d > 0 and c >= 0, coupled across the ranks through u.p; the
// preconditioner M^-1 = diag(1 / w), w another positive diagonal (with w = d CG would end in
// two iterations). Rows are numbered globally so that the system is the same on any number of
// ranks.
struct System {
  PetscInt n = 0, first = 0;
  std::vector<double> d, u, w;
  double c = 0;

  // d in [1 + shift, 1 + shift + spread].
  System(PetscInt global, double coupling, double shift, double spread = 9.0) : c(coupling) {
    int rank = 0, size = 1;
    MPI_Comm_rank(MPI_COMM_WORLD, &rank);
    MPI_Comm_size(MPI_COMM_WORLD, &size);
    n = global / size + (rank < global % size ? 1 : 0);
    for (int r = 0; r < rank; ++r) first += global / size + (r < global % size ? 1 : 0);
    for (PetscInt i = 0; i < n; ++i) {
      const double g = static_cast<double>(first + i);
      d.push_back(shift + 1.0 + spread * std::sin(0.37 * g) * std::sin(0.37 * g));
      u.push_back(std::cos(0.11 * g));
      w.push_back(1.0 + static_cast<double>((first + i) % 3));
    }
  }

  double global_dot(const double* a, const double* b) const {
    double local = 0, sum = 0;
    for (PetscInt i = 0; i < n; ++i) local += a[i] * b[i];
    MPI_Allreduce(&local, &sum, 1, MPI_DOUBLE, MPI_SUM, MPI_COMM_WORLD);
    return sum;
  }
  void multiply(const double* p, double* q) const {
    const double up = global_dot(u.data(), p);
    for (PetscInt i = 0; i < n; ++i) q[i] = d[i] * p[i] + c * up * u[i];
  }
  double rhs(PetscInt i) const { return std::sin(1.3 * static_cast<double>(first + i)) + 0.5; }
};

PetscErrorCode shell_mult(Mat A, Vec x, Vec y) {
  void* ctx = nullptr;
  PetscCall(MatShellGetContext(A, &ctx));
  const double* xa = nullptr;
  double* ya = nullptr;
  PetscCall(VecGetArrayRead(x, &xa));
  PetscCall(VecGetArray(y, &ya));
  static_cast<const System*>(ctx)->multiply(xa, ya);
  PetscCall(VecRestoreArray(y, &ya));
  PetscCall(VecRestoreArrayRead(x, &xa));
  return 0;
}

PetscErrorCode shell_pc(PC pc, Vec x, Vec y) {
  void* ctx = nullptr;
  PetscCall(PCShellGetContext(pc, &ctx));
  const auto* s = static_cast<const System*>(ctx);
  const double* xa = nullptr;
  double* ya = nullptr;
  PetscCall(VecGetArrayRead(x, &xa));
  PetscCall(VecGetArray(y, &ya));
  for (PetscInt i = 0; i < s->n; ++i) ya[i] = xa[i] / s->w[i];
  PetscCall(VecRestoreArray(y, &ya));
  PetscCall(VecRestoreArrayRead(x, &xa));
  return 0;
}

PetscErrorCode count_monitor(KSP, PetscInt, PetscReal, void* ctx) {
  ++*static_cast<int*>(ctx);
  return 0;
}

struct Outcome {
  std::vector<double> x;  // this rank's rows
  PetscInt its = 0;
  KSPConvergedReason reason = KSP_CONVERGED_ITERATING;
  PetscReal rnorm = 0;
  int monitor_calls = 0;
};

// Solves A x = b with KSPCG (fused = false) or ddemcg; guess: the initial x, 0.1 in every row.
Outcome solve(const System& s, bool fused, PetscInt max_it, bool guess) {
  ddem::register_fused_cg();
  Vec x, b;
  Mat A;
  KSP ksp;
  PC pc;
  VecCreateMPI(MPI_COMM_WORLD, s.n, PETSC_DETERMINE, &x);
  VecDuplicate(x, &b);
  double* ba = nullptr;
  VecGetArray(b, &ba);
  for (PetscInt i = 0; i < s.n; ++i) ba[i] = s.rhs(i);
  VecRestoreArray(b, &ba);
  VecSet(x, guess ? 0.1 : 0.0);
  MatCreateShell(MPI_COMM_WORLD, s.n, s.n, PETSC_DETERMINE, PETSC_DETERMINE,
                 const_cast<System*>(&s), &A);
  MatShellSetOperation(A, MATOP_MULT, reinterpret_cast<void (*)(void)>(&shell_mult));
  KSPCreate(MPI_COMM_WORLD, &ksp);
  KSPSetOperators(ksp, A, A);
  KSPSetTolerances(ksp, 1e-10, 1e-50, 1e10, max_it);
  KSPSetInitialGuessNonzero(ksp, guess ? PETSC_TRUE : PETSC_FALSE);
  KSPSetNormType(ksp, KSP_NORM_PRECONDITIONED);
  KSPGetPC(ksp, &pc);
  ddem::FusedCgKernels kernels;
  if (fused) {
    KSPSetType(ksp, ddem::kFusedCgType);
    PCSetType(pc, PCNONE);
    kernels.multiply = [&s](const double* p, double* q) {
      s.multiply(p, q);
      double local = 0;
      for (PetscInt i = 0; i < s.n; ++i) local += p[i] * q[i];
      return local;
    };
    kernels.update = [&s](double alpha, const double* p, const double* q, double* xx, double* r,
                          double* z, double* sums) {
      for (PetscInt i = 0; i < s.n; ++i) {
        if (q) r[i] -= alpha * q[i];
        if (xx) xx[i] += alpha * p[i];
        z[i] = r[i] / s.w[i];
        sums[0] += r[i] * z[i];
        sums[1] += z[i] * z[i];
      }
    };
    EXPECT_EQ(ddem::fused_cg_set_kernels(ksp, &kernels), 0);
  } else {
    KSPSetType(ksp, KSPCG);
    PCSetType(pc, PCSHELL);
    PCShellSetContext(pc, const_cast<System*>(&s));
    PCShellSetApply(pc, &shell_pc);
  }
  Outcome out;
  KSPMonitorSet(ksp, &count_monitor, &out.monitor_calls, nullptr);
  EXPECT_EQ(KSPSolve(ksp, b, x), 0);
  KSPGetIterationNumber(ksp, &out.its);
  KSPGetConvergedReason(ksp, &out.reason);
  KSPGetResidualNorm(ksp, &out.rnorm);
  const double* xa = nullptr;
  VecGetArrayRead(x, &xa);
  out.x.assign(xa, xa + s.n);
  VecRestoreArrayRead(x, &xa);
  KSPDestroy(&ksp);
  MatDestroy(&A);
  VecDestroy(&b);
  VecDestroy(&x);
  return out;
}

double max_difference(const std::vector<double>& a, const std::vector<double>& b) {
  double local = 0, global = 0;
  for (std::size_t i = 0; i < a.size(); ++i) local = std::max(local, std::abs(a[i] - b[i]));
  MPI_Allreduce(&local, &global, 1, MPI_DOUBLE, MPI_MAX, MPI_COMM_WORLD);
  return global;
}

TEST(FusedCg, MakesTheIteratesOfPetscsCg) {
  // Eight iterations of each, from zero and from a guess: the same iterates to round-off.
  const System s(200, 0.5, 0.0);
  for (const bool guess : {false, true}) {
    const Outcome petsc = solve(s, false, 8, guess);
    const Outcome fused = solve(s, true, 8, guess);
    EXPECT_EQ(petsc.its, 8);
    EXPECT_EQ(fused.its, 8);
    EXPECT_NEAR(fused.rnorm, petsc.rnorm, 1e-10 * petsc.rnorm);
    EXPECT_LT(max_difference(fused.x, petsc.x), 1e-12);
    EXPECT_EQ(fused.monitor_calls, petsc.monitor_calls);  // iterations 0 .. 8
  }
}

TEST(FusedCg, ConvergesAsPetscsCgDoes) {
  // A better conditioned system (d in [1, 3]) to the tolerance: the same iteration count and
  // reason, and A x = b to it.
  const System s(200, 0.5, 0.0, 2.0);
  for (const bool guess : {false, true}) {
    const Outcome petsc = solve(s, false, 1000, guess);
    const Outcome fused = solve(s, true, 1000, guess);
    ASSERT_GT(petsc.reason, 0) << KSPConvergedReasons[petsc.reason];
    EXPECT_EQ(fused.reason, petsc.reason) << KSPConvergedReasons[fused.reason];
    EXPECT_GT(petsc.its, 5);
    EXPECT_EQ(fused.its, petsc.its);
    EXPECT_LT(max_difference(fused.x, petsc.x), 1e-10);
    EXPECT_EQ(fused.monitor_calls, fused.its + 1);
    std::vector<double> ax(fused.x.size()), res(fused.x.size());
    s.multiply(fused.x.data(), ax.data());
    for (PetscInt i = 0; i < s.n; ++i) res[i] = (ax[i] - s.rhs(i)) / s.w[i];
    double bb = 0;
    for (PetscInt i = 0; i < s.n; ++i) bb += s.rhs(i) * s.rhs(i) / (s.w[i] * s.w[i]);
    double bnorm = 0;
    MPI_Allreduce(&bb, &bnorm, 1, MPI_DOUBLE, MPI_SUM, MPI_COMM_WORLD);
    EXPECT_LT(std::sqrt(s.global_dot(res.data(), res.data())), 2e-10 * std::sqrt(bnorm));
  }
}

TEST(FusedCg, StopsAtTheIterationLimit) {
  const System s(200, 0.5, 0.0);
  const Outcome petsc = solve(s, false, 3, false);
  const Outcome fused = solve(s, true, 3, false);
  EXPECT_EQ(petsc.reason, KSP_DIVERGED_ITS);
  EXPECT_EQ(fused.reason, KSP_DIVERGED_ITS);
  EXPECT_EQ(fused.its, 3);
  EXPECT_LT(max_difference(fused.x, petsc.x), 1e-12);
}

TEST(FusedCg, RefusesAnIndefiniteOperator) {
  const System s(200, 0.5, -6.0);  // some diagonal entries negative
  const Outcome fused = solve(s, true, 1000, false);
  EXPECT_TRUE(fused.reason == KSP_DIVERGED_INDEFINITE_MAT ||
              fused.reason == KSP_DIVERGED_INDEFINITE_PC)
      << KSPConvergedReasons[fused.reason];
}

TEST(FusedCg, NeedsItsKernels) {
  KSP ksp;
  ddem::register_fused_cg();
  KSPCreate(MPI_COMM_WORLD, &ksp);
  KSPSetType(ksp, KSPGMRES);
  PetscPushErrorHandler(PetscReturnErrorHandler, nullptr);
  const ddem::FusedCgKernels none;
  EXPECT_NE(ddem::fused_cg_set_kernels(ksp, &none), 0) << "a KSP of another type";
  PetscPopErrorHandler();
  KSPDestroy(&ksp);
}

}  // namespace
