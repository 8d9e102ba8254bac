#pragma once
// Converged nonlocal scheme: solves the fixed point of Eq. 32 for the particle strains,
// eps = G(eps), with PETSc SNES. The physics is a callback that evaluates the residual
// eps - G(eps) for the owned particles' strains (6 per particle, distributed by ownership) and,
// for the assembled Jacobian, a callback that fills its 6 x 6 blocks.
#include <mpi.h>

#include <cstddef>
#include <cstdint>
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include "ddem/solver/fused_cg_kernels.hpp"

namespace ddem {

/// Block rows of the residual's Jacobian d(eps - G)/d eps: one row of 6 x 6 blocks per owned
/// particle (local order), columns in global block numbering (this rank's rows are
/// first_row .. first_row + rows - 1). The pattern (row_offset, col) must stay the same while
/// `pattern` does; the values may change at every call.
struct BlockJacobian {
  std::int64_t first_row = 0;
  std::int64_t global_rows = 0;
  std::vector<std::int64_t> row_offset;  ///< rows + 1 entries into col
  std::vector<std::int64_t> col;         ///< global block column of each block
  std::vector<double> values;            ///< 36 per block, column-major
  std::uint64_t pattern = 0;             ///< changes whenever row_offset or col may change
  std::uint64_t contact_set = 0;         ///< changes whenever the contact list is rebuilt
  /// Set by the solver: only the diagonal blocks are wanted (the preconditioner of the contact
  /// operator), one block per row.
  bool diagonal_only = false;
};

/// How the Newton step's linear system is formed.
enum class JacobianMode {
  matrix_free,      ///< finite-difference products (MatCreateSNESMF), no preconditioner
  assembled,        ///< the block Jacobian assembled (MATBAIJ, bs 6), point-block Jacobi
  contact_operator  ///< the exact Jacobian applied by a callback, its block diagonal assembled
};

class StrainSolver {
 public:
  /// residual(eps, r): r = eps - G(eps) for the n local unknowns. Collective over comm.
  using Residual = std::function<void(const double* eps, double* r)>;
  /// jacobian(J, values): brings J's pattern up to date and, if `values`, fills its blocks at the
  /// current positions and frozen topology (the Jacobian does not depend on eps there).
  /// Collective over comm.
  using Jacobian = std::function<void(BlockJacobian& J, bool values)>;
  /// apply(v, out): out = J v for the n local unknowns (contact_operator). Collective over comm.
  using Operator = std::function<void(const double* v, double* out)>;
  /// weight(in, out, inverse): out = W in (inverse: W^-1 in; in may be out), W symmetric
  /// positive definite and block diagonal over the owned particles, such that W J is symmetric
  /// positive definite wherever the residual is affine. Local (no communication).
  using Weight = std::function<void(const double* in, double* out, bool inverse)>;

  struct Result {
    bool converged = false;
    int iterations = 0;         ///< nonlinear iterations
    int linear_iterations = 0;  ///< Krylov iterations, all nonlinear iterations together
    int function_evals = 0;     ///< residual evaluations (including finite-difference ones)
    double residual_norm = 0;   ///< 2-norm of the final residual
    std::string reason;         ///< SNES's converged/diverged reason
    // Wall-clock seconds of this solve (this rank): residual evaluations, Jacobian assembly
    // (block values and MatSetValues), preconditioner set-up, and the whole SNESSolve.
    double residual_seconds = 0, assembly_seconds = 0, pc_setup_seconds = 0, total_seconds = 0;
  };

  /// Options are read with the prefix `prefix` (e.g. "ddem_" -> -ddem_snes_type anderson).
  /// assembled = true: Newton line search with the assembled block Jacobian (MATBAIJ, block size
  /// 6), GMRES with point-block Jacobi, Eisenstat-Walker forcing terms. assembled = false:
  /// matrix-free (finite-difference) Jacobian, GMRES without preconditioner. Both: rtol 1e-10,
  /// atol 1e-14, 50 iterations at most. PETSc must be initialised by the program.
  /// relative_tolerance (the scenario's converged.tolerance) is rtol, the default that
  /// -<prefix>snes_rtol overrides.
  StrainSolver(MPI_Comm comm, std::string prefix, bool assembled = false)
      : StrainSolver(comm, std::move(prefix),
                     assembled ? JacobianMode::assembled : JacobianMode::matrix_free) {}
  /// contact_operator: as assembled, but GMRES applies the exact Jacobian through `apply` (see
  /// solve), and only the block diagonal is assembled, for point-block Jacobi.
  StrainSolver(MPI_Comm comm, std::string prefix, JacobianMode mode,
               double relative_tolerance = 1e-10);
  ~StrainSolver();
  StrainSolver(const StrainSolver&) = delete;
  StrainSolver& operator=(const StrainSolver&) = delete;

  /// Solves in place: eps holds the initial guess (n local values) and gets the solution.
  /// `jacobian` is used by the assembled variant only. `previous` (optional, n values): the
  /// previous step's strains when eps was extrapolated; the assembled variant then converges
  /// when ||F|| <= max(atol, rtol ||F(previous)||), the criterion a solve started from
  /// `previous` has, with F(previous) from the Jacobian. Throws InputError if a PETSc option
  /// selects a solver that cannot work with the assembled Jacobian (naming the option).
  /// contact_operator: `apply` applies the Jacobian (required).
  /// affine (the same on every rank): the caller knows the residual to be affine in eps (bonded
  /// springs only). The assembled and contact-operator variants then solve with SNESKSPONLY,
  /// one residual evaluation and the linear solve converged to the nonlinear target (its true
  /// residual, right preconditioning, is F at the solution), unless the user chose a SNES type or
  /// -<prefix>affine_ksponly false. F(x1) is checked every -<prefix>affine_verify_every such
  /// solves (default 50, 0: never) and first on each new pattern; should it miss the target,
  /// Newton finishes the step and all later ones.
  /// weight and weighted_apply (out = W J v; contact operator): with them, the affine solves
  /// run CG on the weighted system W J dx = -W F, preconditioned by W^-1, whose preconditioned
  /// residual is the plain F at the iterate, so the target is the same, with an initial guess
  /// projected on the last solutions (KSPGUESSFISCHER); -<prefix>affine_cg false, or a Krylov
  /// method or preconditioner chosen by the user (-<prefix>ksp_type, -<prefix>pc_type), keeps
  /// GMRES on J with point-block Jacobi.
  /// fused (optional, with weight and weighted_apply): the same CG with its vector work in
  /// these kernels (multiply: W J v and its inner product; update: W^-1 with the CG updates and
  /// inner products), PETSc's KSP type ddemcg (src/solver/fused_cg.hpp); -<prefix>affine_fused_cg
  /// false keeps PETSc's KSPCG with W^-1 as a shell preconditioner.
  Result solve(std::size_t n, double* eps, const Residual& residual, const Jacobian& jacobian = {},
               const double* previous = nullptr, const Operator& apply = {}, bool affine = false,
               const Weight& weight = {}, const Operator& weighted_apply = {},
               const FusedCgKernels* fused = nullptr);

  /// The SNES type in use ("newtonls", "anderson", ...), after options were applied.
  std::string type() const;
  bool assembled() const;
  /// Whether a solve told `affine` takes the affine shortcut (one residual evaluation): the
  /// assembled and contact-operator variants, unless the user chose a SNES type or
  /// -<prefix>affine_ksponly false, or a check found the map not affine after all.
  bool affine_shortcut() const;
  /// Order of the initial guess's extrapolation from the last converged strains (0: the previous
  /// step's strains, 1: linear, 2: quadratic, 3: cubic), option -<prefix>extrapolation N; default
  /// 3 for the assembled and contact-operator variants, 0 for the matrix-free one.
  int extrapolation_order() const;
  /// The relative tolerance the solves use (rtol: ||F|| <= rtol ||F(previous)||), after the
  /// options: the constructor's, or -<prefix>snes_rtol's if given.
  double relative_tolerance() const;
  /// The assembled Jacobian is kept for up to K solves (option -<prefix>jacobian_lag K, default
  /// 10, 50 for the contact operator, where only the preconditioner lags; 1 assembles at every
  /// solve): positions change little per step, and the convergence test
  /// is on the true residual, so a slightly old Jacobian costs at most an extra iteration. It is
  /// assembled afresh after a rebuild of the contact list and after a solve that needed more
  /// than one Newton iteration.

 private:
  void configure(MPI_Comm comm, std::string prefix, JacobianMode mode, double rtol);
  struct Impl;
  Impl* impl_;
};

}  // namespace ddem
