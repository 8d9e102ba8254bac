#pragma once
// Extreme eigenvalues of a distributed linear operator by power iteration (analysis layer, no
// physics): used for the lagged scheme's iteration matrix (Eq. 38-41).
#include <mpi.h>

#include <cstddef>
#include <functional>
#include <vector>

namespace ddem {

struct ExtremeEigenvalues {
  double dominant = 0;   ///< eigenvalue of largest magnitude; spectral radius = |dominant|
  double other_end = 0;  ///< the eigenvalue farthest from `dominant`
  int iterations = 0;    ///< power iterations used, both together
  bool converged = false;
};

/// out = A v for this rank's n entries (collective: may exchange ghosts).
using LinearMap = std::function<void(const std::vector<double>& v, std::vector<double>& out)>;

/// Power iteration from `start` (this rank's n entries), then a second one on A - dominant I to
/// reach the other end of the spectrum. Converged when the Rayleigh quotient changes by at most
/// `tolerance` relative, after at least 11 iterations. Collective (dot products over comm).
ExtremeEigenvalues extreme_eigenvalues(MPI_Comm comm, const LinearMap& apply,
                                       const std::vector<double>& start, int max_iterations,
                                       double tolerance);

}  // namespace ddem
