// Closed-form spectral radius of the lagged iteration matrix on infinite cubic lattices; the
// derivation is in docs/schemes.md.
#include "ddem/analysis/lattice_limit.hpp"

#include <algorithm>

namespace ddem {

namespace {
constexpr double kPi = 3.14159265358979323846;
}  // namespace

LatticeModes lattice_modes(LatticeType type, double nu) {
  switch (type) {
    case LatticeType::simple_cubic:
      return {1 - 2 * nu, 1 + nu, 0};
    case LatticeType::body_centred_cubic:
      return {4 * (1 - 2 * nu) / 3, 0, 8 * (1 + nu) / 9};
    case LatticeType::face_centred_cubic:
      return {2 * (1 - 2 * nu), (1 + nu) / 2, 1 + nu};
  }
  return {};
}

double lattice_radius_factor(LatticeType type, double nu) {
  const LatticeModes m = lattice_modes(type, nu);
  return std::max({m.volumetric, m.deviatoric, m.shear});
}

double lattice_spectral_radius(LatticeType type, double kn, double E_p, double nu, double rho) {
  return 3 * kn / (kPi * E_p * rho) * lattice_radius_factor(type, nu);
}

double lattice_x_limit(LatticeType type, double nu) {
  return kPi / (3 * lattice_radius_factor(type, nu));
}

std::string lattice_limit_formula(LatticeType type) {
  switch (type) {
    case LatticeType::simple_cubic:
      return "3 k_n (1 + nu_p) / (pi E_p rho) (Eq. B15 and Eq. B16)";
    case LatticeType::body_centred_cubic:
      return "3 k_n / (pi E_p rho) max(8 (1 + nu_p) / 9, 4 (1 - 2 nu_p) / 3)";
    case LatticeType::face_centred_cubic:
      return "3 k_n / (pi E_p rho) max(1 + nu_p, 2 (1 - 2 nu_p))";
  }
  return "?";
}

std::string lattice_name(LatticeType type) {
  switch (type) {
    case LatticeType::simple_cubic:
      return "simple cubic";
    case LatticeType::body_centred_cubic:
      return "body-centred cubic";
    case LatticeType::face_centred_cubic:
      return "face-centred cubic";
  }
  return "?";
}

}  // namespace ddem
