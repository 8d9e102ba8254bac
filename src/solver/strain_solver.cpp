#include "ddem/solver/strain_solver.hpp"

#include <petscsnes.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <initializer_list>
#include <sstream>
#include <stdexcept>

#include "ddem/io/scenario.hpp"
#include "solver/fused_cg.hpp"

namespace ddem {

namespace {

void check(PetscErrorCode ierr, const char* what) {
  if (ierr != 0)
    throw std::runtime_error(std::string("PETSc error ") + std::to_string(static_cast<int>(ierr)) +
                             " in " + what);
}

// The value of a prefixed PETSc option ("" if not given).
std::string option_value(const std::string& prefix, const char* name) {
  char value[256] = {0};
  PetscBool set = PETSC_FALSE;
  PetscOptionsGetString(nullptr, prefix.c_str(), name, value, sizeof value, &set);
  return set ? std::string(value) : std::string();
}

// The option that chose the preconditioner set-up that failed, for the message.
std::string offending_option(const std::string& prefix) {
  for (const char* name : {"-pc_type", "-sub_pc_type", "-ksp_type", "-pc_factor_mat_solver_type"})
    if (const std::string v = option_value(prefix, name); !v.empty())
      return "-" + prefix + std::string(name + 1) + " " + v;
  return "the PETSc options";
}

// Runs a PETSc call that reads the options with PETSc's errors returned instead of printed and
// fatal: a value of the wrong type ("-ddem_jacobian_lag abc") is bad input, exit 2 with one
// message. The options are the same on every rank, so every rank throws.
template <class Call>
void read_options(const std::string& what, const Call& call) {
  PetscPushErrorHandler(PetscReturnErrorHandler, nullptr);
  const PetscErrorCode ierr = call();
  PetscPopErrorHandler();
  if (ierr == 0) return;
  const char* text = nullptr;
  PetscErrorMessage(ierr, &text, nullptr);
  char* given = nullptr;
  PetscOptionsGetAll(nullptr, &given);
  std::string options = given ? given : "";
  PetscFree(given);
  if (options.size() > 300) options = options.substr(0, 300) + " ...";
  throw InputError(what + ": " + (text ? text : "invalid value") +
                   " (a PETSc option after -- has a value of the wrong type or out of range; "
                   "given: " +
                   options + "; -help lists the options and their types)");
}

PetscInt int_option(const std::string& prefix, const char* name, PetscInt fallback) {
  PetscInt value = fallback;
  read_options("PETSc option -" + prefix + std::string(name + 1),
               [&] { return PetscOptionsGetInt(nullptr, prefix.c_str(), name, &value, nullptr); });
  return value;
}

bool bool_option(const std::string& prefix, const char* name, bool fallback) {
  PetscBool value = fallback ? PETSC_TRUE : PETSC_FALSE;
  read_options("PETSc option -" + prefix + std::string(name + 1),
               [&] { return PetscOptionsGetBool(nullptr, prefix.c_str(), name, &value, nullptr); });
  return value == PETSC_TRUE;
}

// Whether any of these prefixed PETSc options is given.
bool any_given(const std::string& prefix, std::initializer_list<const char*> names) {
  for (const char* name : names) {
    PetscBool given = PETSC_FALSE;
    check(PetscOptionsHasName(nullptr, prefix.c_str(), name, &given), "PetscOptionsHasName");
    if (given) return true;
  }
  return false;
}

// PETSc log event of the Jacobian assembly (shown by -log_view beside PCSetUp, KSPSolve,
// SNESFunctionEval).
PetscLogEvent assembly_event() {
  static PetscLogEvent event = [] {
    PetscClassId id = 0;
    PetscLogEvent e = 0;
    PetscClassIdRegister("ddem", &id);
    PetscLogEventRegister("DdemJacAssemble", id, &e);
    return e;
  }();
  return event;
}

}  // namespace

struct StrainSolver::Impl {
  MPI_Comm comm;
  std::string prefix;
  bool assembled = false;  // a matrix is assembled: the Jacobian, or its block diagonal (shell)
  bool shell = false;      // contact_operator: the Krylov operator is `op`, applied by apply_fn
  SNES snes = nullptr;
  // The affine shortcut (docs/schemes.md): where the frozen map is affine, one Newton step with
  // the linear solve converged to the nonlinear target is the solution, so SNESKSPONLY solves
  // it with one residual evaluation; `snes` (Newton) does the rest.
  SNES linear = nullptr;
  bool linear_allowed = false;  // option -affine_ksponly, and no SNES type chosen by the user
  bool linear_failed = false;   // a check found the map not affine after all: Newton from now on
  // The affine solves by CG on W J dx = -W F (option -affine_cg, contact operator, no Krylov
  // method or preconditioner chosen by the user): `weighted` is W J, the preconditioner W^-1.
  bool symmetric = false;
  // With `symmetric`: CG in ddem's fused kernels (KSP type ddemcg; option -affine_fused_cg).
  bool fused = false;
  const FusedCgKernels* fused_kernels = nullptr;  // this solve's
  Mat weighted = nullptr;
  const Weight* weight_fn = nullptr;
  const Operator* weighted_fn = nullptr;
  int verify_every = 50;      // option -affine_verify_every: check F(x1) every K such solves
  double rtol = 0;            // configure(): the constructor's (converged.tolerance)
  double effective_rtol = 0;  // check_options(): rtol after the options (-snes_rtol)
  int linear_solves = 0;      // since the last pattern change
  double linear_target = 0;
  Mat jacobian = nullptr;
  Mat op = nullptr;
  const Operator* apply_fn = nullptr;
  Vec x = nullptr, r = nullptr;
  std::size_t n = static_cast<std::size_t>(-1);
  std::uint64_t pattern = ~std::uint64_t{0};
  std::uint64_t contact_set = ~std::uint64_t{0};
  const Residual* residual = nullptr;
  const Jacobian* jacobian_fn = nullptr;
  BlockJacobian blocks;
  bool pc_checked = false;
  int extrapolation = 0;
  int jacobian_lag = 10;
  int solves_since_assembly = 1 << 30;
  bool last_needed_more = false;
  // The previous step's strains (the caller's array, placed for the solve); scratch.
  Vec reference = nullptr, work = nullptr, image = nullptr;
  bool have_reference = false;
  double target = 0;  // this solve's residual norm to reach
  int evals = 0;
  double residual_seconds = 0, assembly_seconds = 0, pc_setup_seconds = 0;

  static PetscErrorCode form_function(SNES, Vec xv, Vec fv, void* ctx) {
    auto* self = static_cast<Impl*>(ctx);
    const double t0 = MPI_Wtime();
    const PetscScalar* xa = nullptr;
    PetscScalar* fa = nullptr;
    PetscCall(VecGetArrayRead(xv, &xa));
    PetscCall(VecGetArray(fv, &fa));
    (*self->residual)(xa, fa);
    ++self->evals;
    PetscCall(VecRestoreArray(fv, &fa));
    PetscCall(VecRestoreArrayRead(xv, &xa));
    self->residual_seconds += MPI_Wtime() - t0;
    return 0;
  }

  // y = f(x) on the arrays of two PETSc vectors.
  template <class F>
  static PetscErrorCode on_arrays(Vec xv, Vec yv, const F& f) {
    const PetscScalar* xa = nullptr;
    PetscScalar* ya = nullptr;
    PetscCall(VecGetArrayRead(xv, &xa));
    PetscCall(VecGetArray(yv, &ya));
    f(xa, ya);
    PetscCall(VecRestoreArray(yv, &ya));
    PetscCall(VecRestoreArrayRead(xv, &xa));
    return 0;
  }

  static Impl* of_shell(Mat A) {
    void* ctx = nullptr;
    MatShellGetContext(A, &ctx);
    return static_cast<Impl*>(ctx);
  }

  // The contact operator's product (MATSHELL): the exact Jacobian, never stored.
  static PetscErrorCode shell_mult(Mat A, Vec xv, Vec yv) {
    const Impl* self = of_shell(A);
    return on_arrays(xv, yv, [self](const double* x, double* y) { (*self->apply_fn)(x, y); });
  }

  // The weighted system of the symmetric affine path: W F, W J v, and the preconditioner W^-1.
  static PetscErrorCode form_weighted_function(SNES s, Vec xv, Vec fv, void* ctx) {
    PetscCall(form_function(s, xv, fv, ctx));
    return static_cast<Impl*>(ctx)->apply_weight(fv, false);
  }

  static PetscErrorCode weighted_mult(Mat A, Vec xv, Vec yv) {
    const Impl* self = of_shell(A);
    return on_arrays(xv, yv, [self](const double* x, double* y) { (*self->weighted_fn)(x, y); });
  }

  static PetscErrorCode weight_inverse_pc(PC pc, Vec rv, Vec zv) {
    void* ctx = nullptr;
    PetscCall(PCShellGetContext(pc, &ctx));
    const auto* self = static_cast<const Impl*>(ctx);
    return on_arrays(rv, zv,
                     [self](const double* r, double* z) { (*self->weight_fn)(r, z, true); });
  }

  PetscErrorCode apply_weight(Vec v, bool inverse) const {
    PetscScalar* a = nullptr;
    PetscCall(VecGetArray(v, &a));
    (*weight_fn)(a, a, inverse);
    PetscCall(VecRestoreArray(v, &a));
    return 0;
  }

  // The Jacobian is constant during a solve (frozen topology, fixed positions): assembled once
  // per solve, before SNESSolve. Only a matrix-free operator (-snes_mf_operator) is updated to
  // the current point here.
  static PetscErrorCode form_jacobian(SNES, Vec, Mat A, Mat P, void*) {
    if (A != P) {
      PetscCall(MatAssemblyBegin(A, MAT_FINAL_ASSEMBLY));
      PetscCall(MatAssemblyEnd(A, MAT_FINAL_ASSEMBLY));
    }
    return 0;
  }

  // Assembles the matrix and sets the preconditioner up, timing both.
  void assemble(SNES active) {
    if (solves_since_assembly < jacobian_lag && !last_needed_more) {
      ++solves_since_assembly;
      return;
    }
    solves_since_assembly = 1;
    const double t0 = MPI_Wtime();
    PetscLogEventBegin(assembly_event(), 0, 0, 0, 0);
    (*jacobian_fn)(blocks, true);
    check(fill(jacobian), "assembling the Jacobian");
    PetscLogEventEnd(assembly_event(), 0, 0, 0, 0);
    const double t1 = MPI_Wtime();
    assembly_seconds += t1 - t0;
    Mat A = nullptr, P = nullptr;
    check(SNESGetJacobian(active, &A, &P, nullptr, nullptr), "SNESGetJacobian");
    if (P != jacobian) return;  // -snes_mf: nothing assembled is used
    KSP ksp;
    check(SNESGetKSP(active, &ksp), "SNESGetKSP");
    check(KSPSetOperators(ksp, A, P), "KSPSetOperators");
    check(setup_pc(ksp), "KSPSetUp");
    pc_setup_seconds += MPI_Wtime() - t1;
  }

  std::vector<PetscInt> cols;
  PetscErrorCode fill(Mat P) {
    const auto rows = static_cast<PetscInt>(blocks.row_offset.size() - 1);
    for (PetscInt i = 0; i < rows; ++i) {
      const PetscInt row = static_cast<PetscInt>(blocks.first_row) + i;
      const auto b = blocks.row_offset[static_cast<std::size_t>(i)];
      const auto e = blocks.row_offset[static_cast<std::size_t>(i) + 1];
      cols.assign(blocks.col.begin() + b, blocks.col.begin() + e);
      PetscCall(MatSetValuesBlocked(P, 1, &row, static_cast<PetscInt>(cols.size()), cols.data(),
                                    blocks.values.data() + 36 * b, INSERT_VALUES));
    }
    PetscCall(MatAssemblyBegin(P, MAT_FINAL_ASSEMBLY));
    PetscCall(MatAssemblyEnd(P, MAT_FINAL_ASSEMBLY));
    return 0;
  }

  // Preconditioners that need an AIJ matrix (the converged scheme assembles MATBAIJ).
  static bool needs_aij_matrix(PCType type) {
    return is_one_of(type, {PCGAMG, PCHMG, PCML, PCHYPRE, PCBDDC});
  }

  // Krylov methods that apply the transpose of the operator, which the contact operator (a
  // shell matrix) does not provide.
  static bool needs_transpose(KSPType type) {
    return is_one_of(type, {KSPBICG, KSPIBCGS, KSPLSQR, KSPCGNE, KSPCGLS});
  }

  static bool is_one_of(const char* type, std::initializer_list<const char*> types) {
    for (const char* t : types)
      if (type && std::strcmp(type, t) == 0) return true;
    return false;
  }

  // The defaults every SNES of this solver starts from, before the options: GMRES; for the
  // assembled variants point-block Jacobi with right preconditioning (the Krylov residual is
  // then the true linear one, which is the next nonlinear residual where the map is affine),
  // else no preconditioner; rtol (converged.tolerance, 1e-10 unless set), atol 1e-14, 50
  // iterations.
  void set_defaults(SNES s) {
    KSP ksp;
    PC pc;
    check(SNESSetOptionsPrefix(s, prefix.c_str()), "SNESSetOptionsPrefix");
    check(SNESGetKSP(s, &ksp), "SNESGetKSP");
    check(KSPSetType(ksp, KSPGMRES), "KSPSetType");
    check(KSPGetPC(ksp, &pc), "KSPGetPC");
    check(PCSetType(pc, assembled ? PCPBJACOBI : PCNONE), "PCSetType");
    if (assembled) check(KSPSetPCSide(ksp, PC_RIGHT), "KSPSetPCSide");
    check(SNESSetTolerances(s, 1e-14, rtol, 0.0, 50, 10000), "SNESSetTolerances");
  }

  // The first set-up runs with PETSc's errors returned rather than printed: a preconditioner
  // that cannot work with the block matrix is bad input, named in the message. Those known to
  // need an AIJ matrix are refused before their set-up is tried (a failed GAMG set-up leaks
  // its coarsener in PETSc 3.18); the options are the same on every rank, so every rank throws.
  PetscErrorCode setup_pc(KSP ksp) {
    if (pc_checked) return KSPSetUp(ksp);
    PC pc = nullptr;
    PetscCall(KSPGetPC(ksp, &pc));
    PCType type = nullptr;
    PetscCall(PCGetType(pc, &type));
    if (needs_aij_matrix(type)) throw unusable_preconditioner();
    set_up_or_refuse(ksp);
    pc_checked = true;
    return 0;
  }

  // KSPSetUp with PETSc's errors returned: a failure on any rank is bad input on every rank.
  void set_up_or_refuse(KSP ksp) const {
    PetscPushErrorHandler(PetscReturnErrorHandler, nullptr);
    const PetscErrorCode ierr = KSPSetUp(ksp);
    PetscPopErrorHandler();
    int failed = ierr != 0 ? 1 : 0, any = 0;
    MPI_Allreduce(&failed, &any, 1, MPI_INT, MPI_MAX, comm);
    if (any) throw unusable_preconditioner();
  }

  InputError unusable_krylov(const std::string& option) const {
    return InputError("PETSc option " + option +
                      ": the Krylov method cannot work with the converged scheme's linear system "
                      "(right preconditioning" +
                      std::string(shell ? ", an operator applied contact by contact without its "
                                          "transpose"
                                        : "") +
                      "); use gmres (the default), fgmres, lgmres, bcgs, tfqmr or gcr, or "
                      "matrix-free Newton-Krylov (converged.jacobian: matrix_free). Without "
                      "-" +
                      prefix +
                      "ksp_type, the steps whose map is affine use CG on a symmetric weighted "
                      "system of their own");
  }

  InputError unusable_preconditioner() const {
    const std::string option = offending_option(prefix);
    if (option.rfind("-" + prefix + "ksp_type", 0) == 0) return unusable_krylov(option);
    return InputError("PETSc option " + option +
                      ": the preconditioner cannot work with the converged scheme's assembled "
                      "Jacobian (MATBAIJ, block size 6, rows distributed over the ranks); use "
                      "none, jacobi, pbjacobi, bjacobi, asm or sor (ilu and lu on one rank or "
                      "inside bjacobi/asm), or matrix-free Newton-Krylov (converged.jacobian: "
                      "matrix_free)");
  }

  // Convergence as with the previous-step guess: ||F|| <= max(atol, rtol ||F(eps_prev)||), with
  // F(eps_prev) = F(x0) + J (eps_prev - x0) (exact where the map is affine), so that the
  // extrapolated guess saves iterations instead of asking for more digits. The first forcing
  // term of Eisenstat-Walker is chosen so that one linear solve can reach the target. Otherwise
  // PETSc's default test (maximum iterations, divergence, stol, relative to ||F(x0)||).
  static PetscErrorCode converged_test(SNES s, PetscInt it, PetscReal xnorm, PetscReal step,
                                       PetscReal fnorm, SNESConvergedReason* reason, void* ctx) {
    auto* self = static_cast<Impl*>(ctx);
    if (it == 0) PetscCall(self->set_target(s, fnorm));
    if (fnorm <= self->target) {
      *reason = SNES_CONVERGED_FNORM_RELATIVE;
      return 0;
    }
    return SNESConvergedDefault(s, it, xnorm, step, fnorm, reason, nullptr);
  }

  // The linear path's KSP test: the nonlinear target itself, on the true residual (right
  // preconditioning), computed at the first iteration from ||F(x0)|| = ||b||.
  static PetscErrorCode linear_converged(KSP ksp, PetscInt it, PetscReal rnorm,
                                         KSPConvergedReason* reason, void* ctx) {
    auto* self = static_cast<Impl*>(ctx);
    if (it == 0) {
      PetscCall(self->set_target(self->linear, rnorm));
      self->linear_target = self->target;
    }
    PetscInt maxit = 0;
    PetscCall(KSPGetTolerances(ksp, nullptr, nullptr, nullptr, &maxit));
    if (std::isnan(rnorm) || std::isinf(rnorm))
      *reason = KSP_DIVERGED_NANORINF;
    else if (rnorm <= self->target)
      *reason = KSP_CONVERGED_ATOL;
    else if (it >= maxit)
      *reason = KSP_DIVERGED_ITS;
    else
      *reason = KSP_CONVERGED_ITERATING;
    return 0;
  }

  // The fused path's companion product (fused_cg_set_companion): eps_prev - x0, and room for
  // its image under W J.
  std::vector<double> companion, companion_image;
  bool companion_set = false;
  PetscErrorCode prepare_companion() {
    PetscInt local = 0;
    PetscCall(VecGetLocalSize(x, &local));
    const auto m = static_cast<std::size_t>(local);
    companion.resize(m);
    companion_image.resize(m);
    const PetscScalar *xa = nullptr, *ra = nullptr;
    PetscCall(VecGetArrayRead(x, &xa));
    PetscCall(VecGetArrayRead(reference, &ra));
    for (std::size_t i = 0; i < m; ++i) companion[i] = ra[i] - xa[i];
    PetscCall(VecRestoreArrayRead(reference, &ra));
    PetscCall(VecRestoreArrayRead(x, &xa));
    return 0;
  }

  PetscErrorCode set_target(SNES s, PetscReal fnorm0) {
    PetscReal atol = 0, rtol = 0, stol = 0;
    PetscInt maxit = 0, maxf = 0;
    PetscCall(SNESGetTolerances(s, &atol, &rtol, &stol, &maxit, &maxf));
    PetscReal ref = fnorm0;
    Mat A = nullptr, P = nullptr;
    PetscCall(SNESGetJacobian(s, &A, &P, nullptr, nullptr));
    const bool weighted_system = symmetric && s == linear;
    if (have_reference && (P == jacobian || weighted_system)) {
      Vec f = nullptr;
      PetscCall(SNESGetFunction(s, &f, nullptr, nullptr));
      if (weighted_system && fused && fused_kernels) {
        // W J (eps_prev - x0): the fused CG formed it with its first product (companion_set,
        // prepare_companion), else it is formed here. Then W^-1 (W F(x0) + W J (eps_prev -
        // x0)) and its squared norm in one pass: the update kernel with r = the image, q = f,
        // alpha = -1.
        if (!companion_set) {
          PetscCall(prepare_companion());
          fused_kernels->multiply(companion.data(), companion_image.data());
        }
        companion_set = false;
        const PetscScalar* fa = nullptr;
        PetscCall(VecGetArrayRead(f, &fa));
        double sums[2] = {0.0, 0.0};  // companion, no longer needed, takes W^-1 (...)
        fused_kernels->update(-1.0, nullptr, fa, nullptr, companion_image.data(), companion.data(),
                              sums);
        PetscCall(VecRestoreArrayRead(f, &fa));
        PetscCallMPI(MPI_Allreduce(MPI_IN_PLACE, &sums[1], 1, MPI_DOUBLE, MPI_SUM, comm));
        ref = std::sqrt(sums[1]);
      } else {
        PetscCall(VecWAXPY(work, -1.0, x, reference));  // eps_prev - x0
        PetscCall(MatMult(A, work, image));             // the operator: the Jacobian itself
        PetscCall(VecAXPY(image, 1.0, f));              // F(x0) + J (eps_prev - x0)
        if (weighted_system) PetscCall(apply_weight(image, true));  // W F back to F
        PetscCall(VecNorm(image, NORM_2, &ref));
      }
      ref = std::max(ref, fnorm0);
    }
    target = std::max(atol, rtol * ref);
    PetscBool ew = PETSC_FALSE;
    PetscCall(SNESKSPGetUseEW(s, &ew));
    if (ew && fnorm0 > 0 && s == snes) {
      const PetscReal rtol0 = std::clamp(0.5 * target / fnorm0, 1e-12, 0.5);
      PetscCall(SNESKSPSetParametersEW(s, PETSC_DEFAULT, rtol0, PETSC_DEFAULT, PETSC_DEFAULT,
                                       PETSC_DEFAULT, PETSC_DEFAULT, PETSC_DEFAULT));
    }
    return 0;
  }

  // One linear solve to the nonlinear target (the map is affine, so its residual is F(x1)),
  // with F(x1) checked now and then and first on every new contact set. Returns true when the
  // check finds the map not affine after all: Newton must finish the step (and does every later
  // one).
  bool solve_affine(StrainSolver::Result& res) {
    companion_set = false;
    if (symmetric && fused && have_reference) {  // the target's product with the first one
      KSP ksp;
      check(SNESGetKSP(linear, &ksp), "SNESGetKSP");
      check(prepare_companion(), "the target's product");
      check(fused_cg_set_companion(ksp, companion.data(), companion_image.data()),
            "the target's product");
      companion_set = true;
    }
    check(SNESSolve(linear, nullptr, x), "SNESSolve");
    SNESConvergedReason reason;
    check(SNESGetConvergedReason(linear, &reason), "SNESGetConvergedReason");
    KSP ksp;
    check(SNESGetKSP(linear, &ksp), "SNESGetKSP");
    PetscInt lits = 0;
    check(KSPGetIterationNumber(ksp, &lits), "KSPGetIterationNumber");
    PetscReal rnorm = 0;
    check(KSPGetResidualNorm(ksp, &rnorm), "KSPGetResidualNorm");
    res.iterations = 1;
    res.linear_iterations = static_cast<int>(lits);
    res.residual_norm = static_cast<double>(rnorm);
    res.converged = reason > 0;
    if (res.converged) {
      res.reason = "CONVERGED_AFFINE_KSPONLY";
    } else {
      KSPConvergedReason kr;
      check(KSPGetConvergedReason(ksp, &kr), "KSPGetConvergedReason");
      res.reason = std::string(SNESConvergedReasons[reason]) + " (affine step, KSP " +
                   KSPConvergedReasons[kr] + " after " + std::to_string(lits) + " iterations)";
    }
    last_needed_more = false;
    if (!res.converged || verify_every == 0 || linear_solves++ % verify_every != 0) return false;
    Vec f = nullptr;
    check(SNESGetFunction(linear, &f, nullptr, nullptr), "SNESGetFunction");
    check(SNESComputeFunction(linear, x, f), "SNESComputeFunction");
    if (symmetric) check(apply_weight(f, true), "the weight");  // W F back to F
    PetscReal fnorm = 0;
    check(VecNorm(f, NORM_2, &fnorm), "VecNorm");
    res.residual_norm = static_cast<double>(fnorm);
    if (fnorm <= 2.0 * linear_target) return false;
    linear_failed = true;  // a law the caller's affine test does not know of
    assemble(snes);
    return true;
  }

  // Newton (or the SNES the user chose) from x; adds to what an affine attempt counted.
  void solve_newton(StrainSolver::Result& res) {
    check(SNESSolve(snes, nullptr, x), "SNESSolve");
    SNESConvergedReason reason;
    check(SNESGetConvergedReason(snes, &reason), "SNESGetConvergedReason");
    res.converged = reason > 0;
    res.reason = SNESConvergedReasons[reason];
    PetscInt its = 0, lits = 0;
    check(SNESGetIterationNumber(snes, &its), "SNESGetIterationNumber");
    check(SNESGetLinearSolveIterations(snes, &lits), "SNESGetLinearSolveIterations");
    res.iterations += static_cast<int>(its);
    last_needed_more = its > 1;
    res.linear_iterations += static_cast<int>(lits);
    PetscReal fnorm = 0;
    Vec f = nullptr;
    check(SNESGetFunction(snes, &f, nullptr, nullptr), "SNESGetFunction");
    check(VecNorm(f, NORM_2, &fnorm), "VecNorm");
    res.residual_norm = static_cast<double>(fnorm);
  }

  void destroy() {
    if (reference) VecDestroy(&reference);
    if (work) VecDestroy(&work);
    if (image) VecDestroy(&image);
    if (jacobian) MatDestroy(&jacobian);
    if (op) MatDestroy(&op);
    if (weighted) MatDestroy(&weighted);
    if (x) VecDestroy(&x);
    if (r) VecDestroy(&r);
    if (snes) SNESDestroy(&snes);
    if (linear) SNESDestroy(&linear);
  }

  void create_matrix() {
    const auto rows = static_cast<PetscInt>(blocks.row_offset.size() - 1);
    std::vector<PetscInt> d_nnz(static_cast<std::size_t>(rows)), o_nnz(d_nnz.size());
    const PetscInt lo = static_cast<PetscInt>(blocks.first_row), hi = lo + rows;
    for (PetscInt i = 0; i < rows; ++i)
      for (auto e = blocks.row_offset[static_cast<std::size_t>(i)];
           e < blocks.row_offset[static_cast<std::size_t>(i) + 1]; ++e) {
        const auto c = static_cast<PetscInt>(blocks.col[static_cast<std::size_t>(e)]);
        ++(c >= lo && c < hi ? d_nnz : o_nnz)[static_cast<std::size_t>(i)];
      }
    check(MatCreate(comm, &jacobian), "MatCreate");
    check(MatSetSizes(jacobian, 6 * rows, 6 * rows, PETSC_DETERMINE, PETSC_DETERMINE),
          "MatSetSizes");
    check(MatSetType(jacobian, MATBAIJ), "MatSetType");
    check(MatSetBlockSize(jacobian, 6), "MatSetBlockSize");
    check(MatSeqBAIJSetPreallocation(jacobian, 6, 0, d_nnz.data()), "MatSeqBAIJSetPreallocation");
    check(MatMPIBAIJSetPreallocation(jacobian, 6, 0, d_nnz.data(), 0, o_nnz.data()),
          "MatMPIBAIJSetPreallocation");
    check(MatSetOption(jacobian, MAT_NEW_NONZERO_ALLOCATION_ERR, PETSC_TRUE), "MatSetOption");
    check(MatSetOption(jacobian, MAT_NO_OFF_PROC_ENTRIES, PETSC_TRUE), "MatSetOption");
    // A block row is passed as its blocks one after the other, each column-major.
    check(MatSetOption(jacobian, MAT_ROW_ORIENTED, PETSC_FALSE), "MatSetOption");
  }

  // Before any output: the options are applied once to a throwaway SNES of the same prefix and
  // kind, so that a value of the wrong type, or a preconditioner known to need another matrix
  // type, is refused at set-up (exit 2, nothing written) rather than at the first solve.
  void check_options() {
    SNES probe = nullptr;
    check(SNESCreate(comm, &probe), "SNESCreate");
    try {
      check(SNESSetType(probe, SNESNEWTONLS), "SNESSetType");
      set_defaults(probe);
      read_options("the PETSc options of the converged scheme",
                   [&] { return SNESSetFromOptions(probe); });
      check(SNESGetTolerances(probe, nullptr, &effective_rtol, nullptr, nullptr, nullptr),
            "SNESGetTolerances");
      if (!(effective_rtol >= 0 && effective_rtol < 1)) {  // PETSc's range (0: atol only)
        std::ostringstream got;
        got << effective_rtol;
        throw InputError("PETSc option -" + prefix + "snes_rtol " + got.str() +
                         ": expected a number in [0, 1) (the converged scheme's relative "
                         "tolerance; converged.tolerance in the scenario)");
      }
      KSP ksp;
      PC pc;
      PCType type = nullptr;
      check(SNESGetKSP(probe, &ksp), "SNESGetKSP");
      check(KSPGetPC(ksp, &pc), "KSPGetPC");
      check(PCGetType(pc, &type), "PCGetType");
      if (assembled && needs_aij_matrix(type)) throw unusable_preconditioner();
      KSPType ksp_type = nullptr;
      check(KSPGetType(ksp, &ksp_type), "KSPGetType");
      if (shell && needs_transpose(ksp_type))
        throw unusable_krylov("-" + prefix + "ksp_type " + ksp_type);
      if (is_one_of(ksp_type, {kFusedCgType}))
        throw InputError("PETSc option -" + prefix + "ksp_type " + ksp_type +
                         ": ddem's fused CG runs only where ddem chooses it (the affine steps, "
                         "without -" +
                         prefix +
                         "ksp_type); use gmres, fgmres, lgmres, bcgs, "
                         "tfqmr or gcr, or leave the option out");
      if (assembled) probe_setup(ksp);
    } catch (...) {
      SNESDestroy(&probe);
      throw;
    }
    SNESDestroy(&probe);
  }

  // The probe's KSP set up on a stand-in of the real matrix (one identity block of 6 per rank,
  // MATBAIJ as the real one): a Krylov method that needs left preconditioning (cg, minres,
  // richardson, ...) or a preconditioner that cannot work with distributed block rows is refused
  // here, before anything is written, rather than at the first solve.
  void probe_setup(KSP ksp) {
    Mat stand_in = nullptr;
    check(MatCreate(comm, &stand_in), "MatCreate");
    try {
      check(MatSetSizes(stand_in, 6, 6, PETSC_DETERMINE, PETSC_DETERMINE), "MatSetSizes");
      check(MatSetType(stand_in, MATBAIJ), "MatSetType");
      check(MatSetBlockSize(stand_in, 6), "MatSetBlockSize");
      check(MatSeqBAIJSetPreallocation(stand_in, 6, 1, nullptr), "MatSeqBAIJSetPreallocation");
      check(MatMPIBAIJSetPreallocation(stand_in, 6, 1, nullptr, 0, nullptr),
            "MatMPIBAIJSetPreallocation");
      check(MatAssemblyBegin(stand_in, MAT_FINAL_ASSEMBLY), "MatAssemblyBegin");
      check(MatAssemblyEnd(stand_in, MAT_FINAL_ASSEMBLY), "MatAssemblyEnd");
      check(MatShift(stand_in, 1.0), "MatShift");  // the identity
      check(KSPSetOperators(ksp, stand_in, stand_in), "KSPSetOperators");
      set_up_or_refuse(ksp);
    } catch (...) {
      MatDestroy(&stand_in);
      throw;
    }
    MatDestroy(&stand_in);
  }

  void create_snes() {
    check(SNESCreate(comm, &snes), "SNESCreate");
    check(VecCreateMPI(comm, static_cast<PetscInt>(n), PETSC_DETERMINE, &x), "VecCreateMPI");
    check(VecSetBlockSize(x, 6), "VecSetBlockSize");
    check(VecDuplicate(x, &r), "VecDuplicate");
    check(SNESSetFunction(snes, r, &Impl::form_function, this), "SNESSetFunction");
    check(SNESSetType(snes, SNESNEWTONLS), "SNESSetType");
    set_defaults(snes);
    if (assembled) {
      create_matrix();
      if (shell) {
        const auto local = static_cast<PetscInt>(n);
        check(MatCreateShell(comm, local, local, PETSC_DETERMINE, PETSC_DETERMINE, this, &op),
              "MatCreateShell");
        check(MatShellSetOperation(op, MATOP_MULT,
                                   reinterpret_cast<void (*)(void)>(&Impl::shell_mult)),
              "MatShellSetOperation");
      }
      check(SNESSetJacobian(snes, shell ? op : jacobian, jacobian, &Impl::form_jacobian, this),
            "SNESSetJacobian");
      check(VecDuplicate(x, &reference), "VecDuplicate");
      check(VecDuplicate(x, &work), "VecDuplicate");
      check(VecDuplicate(x, &image), "VecDuplicate");
      check(SNESSetConvergenceTest(snes, &Impl::converged_test, this, nullptr),
            "SNESSetConvergenceTest");
      // Inexact Newton: loose linear solves while far from the solution, tight near it.
      check(SNESKSPSetUseEW(snes, PETSC_TRUE), "SNESKSPSetUseEW");
    } else {
      check(MatCreateSNESMF(snes, &jacobian), "MatCreateSNESMF");
      check(SNESSetJacobian(snes, jacobian, jacobian, MatMFFDComputeJacobian, nullptr),
            "SNESSetJacobian");
    }
    read_options("the PETSc options of the converged scheme",
                 [&] { return SNESSetFromOptions(snes); });
    if (assembled && linear_allowed) create_linear();
  }

  // The same operator, preconditioner and options as `snes`, type SNESKSPONLY, and the linear
  // solve converged to the nonlinear target.
  // With `symmetric`: CG on W J dx = -W F(x0), preconditioned by W^-1 (a shell), the norm
  // of the preconditioned residual W^-1 (W F) = F; set before and after the options, which
  // choose no Krylov method or preconditioner here.
  void create_linear() {
    check(SNESCreate(comm, &linear), "SNESCreate");
    check(SNESSetFunction(linear, r,
                          symmetric ? &Impl::form_weighted_function : &Impl::form_function, this),
          "SNESSetFunction");
    check(SNESSetType(linear, SNESKSPONLY), "SNESSetType");
    if (symmetric) {
      const auto local = static_cast<PetscInt>(n);
      check(MatCreateShell(comm, local, local, PETSC_DETERMINE, PETSC_DETERMINE, this, &weighted),
            "MatCreateShell");
      check(MatShellSetOperation(weighted, MATOP_MULT,
                                 reinterpret_cast<void (*)(void)>(&Impl::weighted_mult)),
            "MatShellSetOperation");
      check(MatSetOption(weighted, MAT_SPD, PETSC_TRUE), "MatSetOption");
      check(SNESSetJacobian(linear, weighted, weighted, &Impl::form_jacobian, this),
            "SNESSetJacobian");
    } else {
      check(SNESSetJacobian(linear, shell ? op : jacobian, jacobian, &Impl::form_jacobian, this),
            "SNESSetJacobian");
    }
    set_defaults(linear);
    KSP ksp;
    check(SNESGetKSP(linear, &ksp), "SNESGetKSP");
    if (symmetric) check(use_weighted_cg(ksp, true), "setting up CG on the weighted system");
    // A linear solve that needs more is failing (-ddem_ksp_max_it overrides).
    check(KSPSetTolerances(ksp, PETSC_DEFAULT, PETSC_DEFAULT, PETSC_DEFAULT, 1000),
          "KSPSetTolerances");
    read_options("the PETSc options of the converged scheme",
                 [&] { return SNESSetFromOptions(linear); });
    if (symmetric) check(use_weighted_cg(ksp, false), "setting up CG on the weighted system");
    check(SNESKSPSetUseEW(linear, PETSC_FALSE), "SNESKSPSetUseEW");
    check(KSPSetConvergenceTest(ksp, &Impl::linear_converged, this, nullptr),
          "KSPSetConvergenceTest");
  }

  // with_guess (before the options, which may choose another): the initial guess from the
  // last solutions (Fischer's model 3, 6 of them); the operator changes little between steps.
  PetscErrorCode use_weighted_cg(KSP ksp, bool with_guess) {
    if (with_guess) {
      KSPGuess guess = nullptr;
      PetscCall(KSPGetGuess(ksp, &guess));
      PetscCall(KSPGuessSetType(guess, KSPGUESSFISCHER));
      PetscCall(KSPGuessFischerSetModel(guess, 3, 6));
    }
    PC pc = nullptr;
    PetscCall(KSPSetType(ksp, fused ? kFusedCgType : KSPCG));
    PetscCall(KSPSetPCSide(ksp, PC_LEFT));
    PetscCall(KSPSetNormType(ksp, KSP_NORM_PRECONDITIONED));
    PetscCall(KSPGetPC(ksp, &pc));
    if (fused) return PCSetType(pc, PCNONE);  // W^-1 is applied in the update kernel
    PetscCall(PCSetType(pc, PCSHELL));
    PetscCall(PCShellSetContext(pc, this));
    PetscCall(PCShellSetApply(pc, &Impl::weight_inverse_pc));
    PetscCall(PCShellSetName(pc, "ddem strain weight W^-1"));
    return 0;
  }

  // (Re)creates the SNES, vectors and matrix when the local size or the pattern changes
  // (migration, neighbor-list rebuilds).
  void setup(std::size_t n_local) {
    if (assembled) {
      (*jacobian_fn)(blocks, false);
      if (blocks.contact_set != contact_set) {
        contact_set = blocks.contact_set;
        linear_solves = 0;  // check the shortcut again on the new contact set
      }
      if (n_local == n && snes && blocks.pattern == pattern) return;
      solves_since_assembly = 1 << 30;
      pattern = blocks.pattern;
    } else if (n_local == n && snes) {
      return;
    }
    destroy();
    n = n_local;
    create_snes();
  }
};

StrainSolver::StrainSolver(MPI_Comm comm, std::string prefix, JacobianMode mode,
                           double relative_tolerance)
    : impl_(new Impl) {
  // A refused option throws from here, where no destructor runs: the Impl goes with it.
  try {
    configure(comm, std::move(prefix), mode, relative_tolerance);
  } catch (...) {
    impl_->destroy();
    delete impl_;
    throw;
  }
}

void StrainSolver::configure(MPI_Comm comm, std::string prefix, JacobianMode mode, double rtol) {
  const bool assembled = mode != JacobianMode::matrix_free;
  PetscBool initialised = PETSC_FALSE;
  PetscInitialized(&initialised);
  if (!initialised) {
    throw std::runtime_error(
        "the converged scheme needs PETSc: the program must call PetscInitialize first");
  }
  impl_->comm = comm;
  impl_->prefix = std::move(prefix);
  impl_->rtol = rtol;
  impl_->assembled = assembled;
  impl_->shell = mode == JacobianMode::contact_operator;
  impl_->blocks.diagonal_only = impl_->shell;
  const std::string& pre = impl_->prefix;
  const PetscInt order = int_option(pre, "-extrapolation", assembled ? 3 : 0);
  if (order < 0 || order > 3)
    throw InputError("PETSc option -" + impl_->prefix + "extrapolation " + std::to_string(order) +
                     ": expected 0 (previous strains), 1 (linear), 2 (quadratic) or 3 (cubic)");
  impl_->extrapolation = static_cast<int>(order);
  // The contact operator is always current; only its preconditioner (the block diagonal) lags.
  const PetscInt lag = int_option(pre, "-jacobian_lag", impl_->shell ? 50 : 10);
  if (lag < 1)
    throw InputError("PETSc option -" + impl_->prefix + "jacobian_lag " + std::to_string(lag) +
                     ": expected a whole number >= 1 (solves an assembled Jacobian is kept for)");
  impl_->jacobian_lag = static_cast<int>(lag);
  const bool shortcut = bool_option(pre, "-affine_ksponly", true);
  const PetscInt every = int_option(pre, "-affine_verify_every", 50);
  if (every < 0)
    throw InputError("PETSc option -" + impl_->prefix + "affine_verify_every " +
                     std::to_string(every) +
                     ": expected a whole number >= 0 (affine solves between two checks of the "
                     "nonlinear residual; 0: never checked)");
  impl_->verify_every = static_cast<int>(every);
  // A SNES type or a matrix-free Jacobian chosen by the user is always honoured.
  const bool user_method = any_given(pre, {"-snes_type", "-snes_mf", "-snes_mf_operator"});
  impl_->linear_allowed = assembled && shortcut && !user_method;
  // CG on the weighted system unless the user chose the linear solver.
  const bool user_linear = any_given(pre, {"-ksp_type", "-pc_type"});
  const bool cg = bool_option(pre, "-affine_cg", true);  // read (and checked) in every mode
  impl_->symmetric = impl_->linear_allowed && impl_->shell && !user_linear && cg;
  const bool fused = bool_option(pre, "-affine_fused_cg", true);  // read in every mode too
  impl_->fused = impl_->symmetric && fused;
  check(register_fused_cg(), "registering the fused CG");  // known, so that options can name it
  impl_->check_options();
}

StrainSolver::~StrainSolver() {
  impl_->destroy();
  delete impl_;
}

StrainSolver::Result StrainSolver::solve(std::size_t n, double* eps, const Residual& residual,
                                         const Jacobian& jacobian, const double* previous,
                                         const Operator& apply, bool affine, const Weight& weight,
                                         const Operator& weighted_apply,
                                         const FusedCgKernels* fused) {
  const double t0 = MPI_Wtime();
  Impl& s = *impl_;
  if (s.assembled && !jacobian)
    throw std::logic_error("StrainSolver: the assembled variant needs the Jacobian callback");
  if (s.shell && !apply)
    throw std::logic_error("StrainSolver: the contact operator needs the operator callback");
  if (s.symmetric && (!weight || !weighted_apply))
    throw std::logic_error("StrainSolver: the symmetric affine solve needs the weight callbacks");
  if (s.fused && (!fused || !fused->multiply || !fused->update))
    throw std::logic_error("StrainSolver: the fused CG needs its kernels");
  s.fused_kernels = fused;
  s.apply_fn = &apply;
  s.weight_fn = &weight;
  s.weighted_fn = &weighted_apply;
  s.residual = &residual;
  s.jacobian_fn = &jacobian;
  s.evals = 0;
  s.residual_seconds = s.assembly_seconds = s.pc_setup_seconds = 0;
  const double ts = MPI_Wtime();
  s.setup(n);  // the pattern tells whether to recreate the matrix
  s.assembly_seconds += MPI_Wtime() - ts;
  const bool linear = affine && s.linear && !s.linear_failed;
  // The symmetric affine path's preconditioner is W^-1: nothing to assemble for it.
  if (s.assembled && !(linear && s.symmetric)) s.assemble(linear ? s.linear : s.snes);
  // The solve works in the caller's arrays: eps is the solution vector's, previous the
  // reference's (only read), for the solve only.
  struct Placed {
    Vec v = nullptr;
    ~Placed() {
      if (v) VecResetArray(v);
    }
  } placed_x, placed_reference;
  check(VecPlaceArray(s.x, eps), "VecPlaceArray");
  placed_x.v = s.x;
  s.have_reference = previous != nullptr && s.reference != nullptr;
  if (s.have_reference) {
    check(VecPlaceArray(s.reference, const_cast<double*>(previous)), "VecPlaceArray");
    placed_reference.v = s.reference;
  }

  Result res;
  bool newton = !linear;
  if (linear && s.fused) {
    KSP ksp;
    check(SNESGetKSP(s.linear, &ksp), "SNESGetKSP");
    check(fused_cg_set_kernels(ksp, fused), "the fused CG's kernels");
  }
  if (linear) newton = s.solve_affine(res);
  if (newton) s.solve_newton(res);
  res.function_evals = s.evals;
  s.residual = nullptr;
  s.jacobian_fn = nullptr;
  s.apply_fn = nullptr;
  s.weight_fn = nullptr;
  s.weighted_fn = nullptr;
  s.fused_kernels = nullptr;
  res.residual_seconds = s.residual_seconds;
  res.assembly_seconds = s.assembly_seconds;
  res.pc_setup_seconds = s.pc_setup_seconds;
  res.total_seconds = MPI_Wtime() - t0;
  return res;
}

std::string StrainSolver::type() const {
  if (!impl_->snes) return "newtonls";
  SNESType t;
  SNESGetType(impl_->snes, &t);
  return t ? t : "";
}

bool StrainSolver::assembled() const { return impl_->assembled; }

bool StrainSolver::affine_shortcut() const {
  return impl_->linear_allowed && !impl_->linear_failed;
}

int StrainSolver::extrapolation_order() const { return impl_->extrapolation; }

double StrainSolver::relative_tolerance() const { return impl_->effective_rtol; }

}  // namespace ddem
