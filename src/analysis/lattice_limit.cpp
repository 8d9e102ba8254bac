// Closed-form spectral radius of the lagged iteration matrix on infinite cubic lattices; the
// derivation is in docs/schemes.md.
#include "ddem/analysis/lattice_limit.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>

namespace ddem {

namespace {
constexpr double kPi = 3.14159265358979323846;
constexpr int kTabledShells = 4;  // gaps of shells 1-4 (the fourth only to count up to it)

// The mode factors of one set of neighbour directions, in 18ths (volumetric times 1 - 2 nu,
// deviatoric and shear times 1 + nu): the sums of (n.eps.n) n (x) n over the set.
struct ShellFactors {
  int volumetric, deviatoric, shear;
};
constexpr ShellFactors kAxes{18, 18, 0};           // <100>, 6 neighbours
constexpr ShellFactors kDiagonals{24, 0, 16};      // <111>, 8
constexpr ShellFactors kFaceDiagonals{36, 9, 18};  // <110>, 12

// Directions and gaps (units of rho) of each lattice's shells, nearest first. FCC's third shell
// (<211>, 24 neighbours) has no factors here.
struct Shell {
  const ShellFactors* factors;
  double gap;
};
struct LatticeShells {
  Shell shell[kTabledShells];
  int with_factors;
};

LatticeShells shells_of(LatticeType type) {
  const double r2 = std::sqrt(2.0), r3 = std::sqrt(3.0);
  switch (type) {
    // Shell distances: SC (a = 2 rho) a, a sqrt(2), a sqrt(3), 2 a; BCC (a = 4 rho / sqrt(3))
    // a sqrt(3) / 2, a, a sqrt(2), a sqrt(11) / 2; FCC (a = 2 sqrt(2) rho) a / sqrt(2), a,
    // a sqrt(3 / 2), a sqrt(2).
    case LatticeType::simple_cubic:
      return {{{&kAxes, 0}, {&kFaceDiagonals, 2 * r2 - 2}, {&kDiagonals, 2 * r3 - 2}, {nullptr, 2}},
              3};
    case LatticeType::body_centred_cubic:
      return {{{&kDiagonals, 0},
               {&kAxes, 4 / r3 - 2},
               {&kFaceDiagonals, 4 * r2 / r3 - 2},
               {nullptr, 2 * std::sqrt(11.0) / r3 - 2}},
              3};
    case LatticeType::face_centred_cubic:
      return {{{&kFaceDiagonals, 0}, {&kAxes, 2 * r2 - 2}, {nullptr, 2 * r3 - 2}, {nullptr, 2}}, 2};
  }
  return {};
}

// The summed factors in 18ths of the bonded shells.
ShellFactors summed(const LatticeBonding& b) {
  const LatticeShells s = shells_of(b.type);
  ShellFactors f{0, 0, 0};
  for (int k = 0; k < std::min(b.shells, s.with_factors); ++k) {
    f.volumetric += s.shell[k].factors->volumetric;
    f.deviatoric += s.shell[k].factors->deviatoric;
    f.shear += s.shell[k].factors->shear;
  }
  return f;
}

// "a (1 + nu_p) / b" for the factor n / 18, reduced.
std::string term(int eighteenths, const char* bracket) {
  const int g = std::gcd(eighteenths, 18), num = eighteenths / g, den = 18 / g;
  std::string s = num == 1 ? std::string(bracket) : std::to_string(num) + " (" + bracket + ")";
  if (den != 1) s += " / " + std::to_string(den);
  return s;
}
}  // namespace

double lattice_shell_gap(LatticeType type, int shell) {
  if (shell < 1 || shell > kTabledShells) return std::nan("");
  return shells_of(type).shell[shell - 1].gap;
}

LatticeBonding lattice_bonding(const Scenario& sc) {
  const LatticeType type = sc.specimen.lattice->type;
  int shells = 1;
  if (sc.material.bond.enabled)
    while (shells < kTabledShells &&
           lattice_shell_gap(type, shells + 1) <= sc.material.bond.gap_tolerance)
      ++shells;
  return {type, shells};
}

bool has_closed_form(const LatticeBonding& b) {
  return b.shells >= 1 && b.shells <= shells_of(b.type).with_factors;
}

LatticeModes lattice_modes(const LatticeBonding& b, double nu) {
  const ShellFactors f = summed(b);
  return {f.volumetric * (1 - 2 * nu) / 18, f.deviatoric * (1 + nu) / 18, f.shear * (1 + nu) / 18};
}

double lattice_radius_factor(const LatticeBonding& b, double nu) {
  const LatticeModes m = lattice_modes(b, nu);
  return std::max({m.volumetric, m.deviatoric, m.shear});
}

double lattice_spectral_radius(const LatticeBonding& b, double kn, double E_p, double nu,
                               double rho) {
  return 3 * kn / (kPi * E_p * rho) * lattice_radius_factor(b, nu);
}

double lattice_x_limit(const LatticeBonding& b, double nu) {
  return kPi / (3 * lattice_radius_factor(b, nu));
}

std::string lattice_limit_formula(const LatticeBonding& b) {
  if (b.type == LatticeType::simple_cubic && b.shells == 1)
    return "3 k_n (1 + nu_p) / (pi E_p rho) (Eq. B15 and Eq. B16)";
  // Deviatoric and shear both scale with 1 + nu > 0: the larger coefficient is the one.
  const ShellFactors f = summed(b);
  return "3 k_n / (pi E_p rho) max(" + term(std::max(f.deviatoric, f.shear), "1 + nu_p") + ", " +
         term(f.volumetric, "1 - 2 nu_p") + ")";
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

std::string lattice_description(const LatticeBonding& b) {
  static const char* const reach[] = {"", "", " (bonds to the second neighbours)",
                                      " (bonds to the third neighbours)"};
  if (b.shells <= 1) return lattice_name(b.type);
  if (b.shells <= 3) return lattice_name(b.type) + reach[b.shells];
  return lattice_name(b.type) + " (bonds beyond the third neighbours)";
}

}  // namespace ddem
