#pragma once
// Converged nonlocal scheme (infrastructure): solves the fixed point of Eq. 32 for the particle
// strains, eps = G(eps), with PETSc SNES. The physics is a callback that evaluates the residual
// eps - G(eps) for the owned particles' strains (6 per particle, distributed by ownership).
#include <mpi.h>

#include <cstddef>
#include <functional>
#include <string>

namespace ddem {

class StrainSolver {
 public:
  /// residual(eps, r): r = eps - G(eps) for the n local unknowns. Collective over comm.
  using Residual = std::function<void(const double* eps, double* r)>;

  struct Result {
    bool converged = false;
    int iterations = 0;         ///< nonlinear iterations
    int linear_iterations = 0;  ///< Krylov iterations, all nonlinear iterations together
    int function_evals = 0;     ///< residual evaluations (including finite-difference ones)
    double residual_norm = 0;   ///< 2-norm of the final residual
    std::string reason;         ///< SNES's converged/diverged reason
  };

  /// Options are read with the prefix `prefix` (e.g. "ddem_" -> -ddem_snes_type anderson).
  /// Defaults: Newton line search with a matrix-free (finite-difference) Jacobian, GMRES, no
  /// preconditioner, rtol 1e-10, atol 1e-14. PETSc must be initialised by the program.
  StrainSolver(MPI_Comm comm, std::string prefix);
  ~StrainSolver();
  StrainSolver(const StrainSolver&) = delete;
  StrainSolver& operator=(const StrainSolver&) = delete;

  /// Solves in place: eps holds the initial guess (n local values) and gets the solution.
  Result solve(std::size_t n, double* eps, const Residual& residual);

  /// The SNES type in use ("newtonls", "anderson", ...), after options were applied.
  std::string type() const;

 private:
  struct Impl;
  Impl* impl_;
};

}  // namespace ddem
