#pragma once
// Closed-form convergence limits of the lagged scheme (Eq. 37-41) on infinite nearest-neighbour
// lattices of equal spheres: the spectral radius of the iteration matrix B (Appendix B, Eq. B15
// for simple cubic; the same analysis for body-centred and face-centred cubic). The derivation
// is in docs/schemes.md ("Closed-form limits of infinite lattices").
#include <string>

#include "ddem/io/scenario.hpp"

namespace ddem {

/// The eigenvalues of B on an infinite lattice are -c times these factors, c = 3 k_n / (pi E_p
/// rho), one per cubic symmetry class of the uniform strain: volumetric (tr eps), diagonal
/// deviatoric (tr eps = 0, no shear) and shear. Nonuniform strain fields give smaller moduli.
struct LatticeModes {
  double volumetric = 0;  ///< SC 1 - 2 nu, BCC 4 (1 - 2 nu) / 3, FCC 2 (1 - 2 nu)
  double deviatoric = 0;  ///< SC 1 + nu,   BCC 0,                FCC (1 + nu) / 2
  double shear = 0;       ///< SC 0,        BCC 8 (1 + nu) / 9,   FCC 1 + nu
};

/// Mode factors of the lattice type at Poisson's ratio nu_p in (-1, 0.5).
LatticeModes lattice_modes(LatticeType type, double nu_p);

/// rho(B) / c: the largest mode factor (|eigenvalue| / c).
double lattice_radius_factor(LatticeType type, double nu_p);

/// rho(B) = c lattice_radius_factor, c = 3 k_n / (pi E_p rho), for the infinite lattice.
double lattice_spectral_radius(LatticeType type, double kn, double E_p, double nu_p, double rho);

/// The stability limit of x = k_n / (E_p rho): rho(B) < 1 for x < pi / (3 factor).
double lattice_x_limit(LatticeType type, double nu_p);

/// The formula in words, e.g. "3 k_n / (pi E_p rho) max(8 (1 + nu_p) / 9, 4 (1 - 2 nu_p) / 3)".
std::string lattice_limit_formula(LatticeType type);

/// "simple cubic", "body-centred cubic", "face-centred cubic".
std::string lattice_name(LatticeType type);

}  // namespace ddem
