#pragma once
// Closed-form convergence limits of the lagged scheme (Eq. 37-41) on infinite lattices of equal
// spheres: the spectral radius of the iteration matrix B (Appendix B, Eq. B15 for the simple-cubic
// lattice with nearest-neighbour bonds; the same analysis for body-centred and face-centred cubic,
// and for bonds that also reach the second or third neighbours). The derivation is in
// docs/schemes.md ("Closed-form limits of infinite lattices").
#include <string>

#include "ddem/io/scenario.hpp"

namespace ddem {

/// A lattice and how far its bonds reach: shells = 1 bonds the nearest neighbours only, 2 the
/// second neighbours as well, 3 the third too. Closed forms exist for shells 1-3 of simple and
/// body-centred cubic and 1-2 of face-centred cubic (its third shell, along <211>, is not tabled).
struct LatticeBonding {
  LatticeType type = LatticeType::simple_cubic;
  int shells = 1;
  LatticeBonding(LatticeType t, int s = 1) : type(t), shells(s) {}  // NOLINT: a type alone is 1
};

/// The gap between two spheres of radius rho in the given neighbour shell (1 = nearest), in units
/// of rho: 0 for shell 1; BCC 4/sqrt(3) - 2 = 0.309 for shell 2; SC and FCC 2 sqrt(2) - 2 = 0.828.
double lattice_shell_gap(LatticeType type, int shell);

/// The bonding of the scenario's lattice specimen: the shells whose gap is within
/// material.bond.gap_tolerance (of the radius; all bonded pairs are candidates, see the neighbour
/// skin), nearest only when bonds are off (touching pairs still push). Requires specimen.lattice.
LatticeBonding lattice_bonding(const Scenario& sc);

/// Whether the closed form below is known for this bonding.
bool has_closed_form(const LatticeBonding& b);

/// The eigenvalues of B on an infinite lattice are -c times these factors, c = 3 k_n / (pi E_p
/// rho), one per cubic symmetry class of the uniform strain: volumetric (tr eps), diagonal
/// deviatoric (tr eps = 0, no shear) and shear. Nonuniform strain fields give smaller moduli.
/// Each bonded shell adds the factors of its directions: <100> (6) 1 - 2 nu, 1 + nu, 0;
/// <111> (8) 4 (1 - 2 nu) / 3, 0, 8 (1 + nu) / 9; <110> (12) 2 (1 - 2 nu), (1 + nu) / 2, 1 + nu.
struct LatticeModes {
  double volumetric = 0;  ///< nearest shell: SC 1 - 2 nu, BCC 4 (1 - 2 nu) / 3, FCC 2 (1 - 2 nu)
  double deviatoric = 0;  ///< nearest shell: SC 1 + nu,   BCC 0,                FCC (1 + nu) / 2
  double shear = 0;       ///< nearest shell: SC 0,        BCC 8 (1 + nu) / 9,   FCC 1 + nu
};

/// Mode factors of the bonding at Poisson's ratio nu_p in (-1, 0.5); has_closed_form(b) required.
LatticeModes lattice_modes(const LatticeBonding& b, double nu_p);

/// rho(B) / c: the largest mode factor (|eigenvalue| / c).
double lattice_radius_factor(const LatticeBonding& b, double nu_p);

/// rho(B) = c lattice_radius_factor, c = 3 k_n / (pi E_p rho), for the infinite lattice.
double lattice_spectral_radius(const LatticeBonding& b, double kn, double E_p, double nu_p,
                               double rho);

/// The stability limit of x = k_n / (E_p rho): rho(B) < 1 for x < pi / (3 factor).
double lattice_x_limit(const LatticeBonding& b, double nu_p);

/// The formula in words, e.g. "3 k_n / (pi E_p rho) max(8 (1 + nu_p) / 9, 4 (1 - 2 nu_p) / 3)".
std::string lattice_limit_formula(const LatticeBonding& b);

/// "simple cubic", "body-centred cubic", "face-centred cubic".
std::string lattice_name(LatticeType type);

/// The lattice's name with its bonds, e.g. "body-centred cubic (bonds to the second neighbours)".
std::string lattice_description(const LatticeBonding& b);

}  // namespace ddem
