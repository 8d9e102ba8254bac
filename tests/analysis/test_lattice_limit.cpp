// Closed-form limits of the lagged scheme on infinite cubic lattices (analysis/lattice_limit):
// the table of mode factors per bonded shell against an independent evaluation of the uniform
// strain map from the neighbour vectors of each lattice, the shells a gap tolerance bonds, and
// the formulas the messages print. ddem stability's rho(B) of finite lattices meeting these
// closed forms is checked in mpitest_stability (LatticeLimit).
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <string>
#include <vector>

#include "ddem/analysis/lattice_limit.hpp"
#include "ddem/io/scenario.hpp"
#include "test_paths.hpp"

namespace {

using ddem::LatticeBonding;
using ddem::LatticeType;
using Vec = std::array<double, 3>;
using Tensor = std::array<std::array<double, 3>, 3>;

// Lattice sites (unit cell size a) within a cube of half-width 3 a around the origin.
std::vector<Vec> sites(LatticeType type) {
  std::vector<Vec> basis{{0, 0, 0}};
  if (type == LatticeType::body_centred_cubic) basis.push_back({0.5, 0.5, 0.5});
  if (type == LatticeType::face_centred_cubic)
    basis.insert(basis.end(), {{0.5, 0.5, 0}, {0.5, 0, 0.5}, {0, 0.5, 0.5}});
  std::vector<Vec> out;
  for (int i = -3; i <= 3; ++i)
    for (int j = -3; j <= 3; ++j)
      for (int k = -3; k <= 3; ++k)
        for (const Vec& b : basis) out.push_back({i + b[0], j + b[1], k + b[2]});
  return out;
}

// The unit vectors to the neighbours of the first `shells` distinct distances, and the gap of
// each shell in units of the touching radius (nearest neighbours touch: rho = d_1 / 2).
struct Neighbours {
  std::vector<Vec> n;
  std::vector<double> gaps;
};
Neighbours neighbours(LatticeType type, int shells) {
  std::vector<double> dist;
  for (const Vec& s : sites(type)) {
    const double d = std::sqrt(s[0] * s[0] + s[1] * s[1] + s[2] * s[2]);
    if (d < 1e-9) continue;
    bool known = false;
    for (double e : dist) known |= std::abs(e - d) < 1e-9;
    if (!known) dist.push_back(d);
  }
  std::sort(dist.begin(), dist.end());
  Neighbours out;
  const double rho = dist[0] / 2;
  for (int k = 0; k < shells; ++k) out.gaps.push_back((dist[k] - 2 * rho) / rho);
  for (const Vec& s : sites(type)) {
    const double d = std::sqrt(s[0] * s[0] + s[1] * s[1] + s[2] * s[2]);
    if (d > 1e-9 && d < dist[shells - 1] + 1e-9) out.n.push_back({s[0] / d, s[1] / d, s[2] / d});
  }
  return out;
}

// The uniform strain map of docs/schemes.md divided by -c and with the compliance of nu_p:
// sigma' ~ (1/2) sum_c (n.eps.n) n (x) n (the E_p and c factors taken out), eps' = D sigma'.
Tensor map(const std::vector<Vec>& n, const Tensor& eps, double nu) {
  Tensor s{};
  for (const Vec& v : n) {
    double nen = 0;
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b) nen += v[a] * eps[a][b] * v[b];
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b) s[a][b] += 0.5 * nen * v[a] * v[b];
  }
  const double tr = s[0][0] + s[1][1] + s[2][2];
  Tensor e{};
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 3; ++b) e[a][b] = (1 + nu) * s[a][b] - (a == b ? nu * tr : 0.0);
  return e;
}

// The factor by which `map` scales a mode strain, checking that the mode is an eigenvector.
double eigenvalue(const std::vector<Vec>& n, const Tensor& mode, double nu) {
  const Tensor e = map(n, mode, nu);
  int a0 = 0, b0 = 0;
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 3; ++b)
      if (std::abs(mode[a][b]) > std::abs(mode[a0][b0])) a0 = a, b0 = b;
  const double lambda = e[a0][b0] / mode[a0][b0];
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 3; ++b)
      EXPECT_NEAR(e[a][b], lambda * mode[a][b], 1e-12) << "not an eigenvector";
  return lambda;
}

struct Case {
  LatticeType type;
  int shells;
};

class ShellTable : public ::testing::TestWithParam<Case> {};

TEST_P(ShellTable, ModeFactorsMatchTheNeighbourSums) {
  const auto [type, shells] = GetParam();
  const LatticeBonding b{type, shells};
  ASSERT_TRUE(ddem::has_closed_form(b));
  const Neighbours nb = neighbours(type, shells);
  for (int k = 1; k <= shells; ++k)
    EXPECT_NEAR(ddem::lattice_shell_gap(type, k), nb.gaps[k - 1], 1e-12) << "shell " << k;
  const Tensor volumetric{{{1, 0, 0}, {0, 1, 0}, {0, 0, 1}}};
  const Tensor deviatoric{{{1, 0, 0}, {0, -1, 0}, {0, 0, 0}}};
  const Tensor shear{{{0, 1, 0}, {1, 0, 0}, {0, 0, 0}}};
  for (double nu : {-0.3, 0.01, 0.125, 0.3, 0.49}) {
    const ddem::LatticeModes m = ddem::lattice_modes(b, nu);
    EXPECT_NEAR(m.volumetric, eigenvalue(nb.n, volumetric, nu), 1e-12) << nu;
    EXPECT_NEAR(m.deviatoric, eigenvalue(nb.n, deviatoric, nu), 1e-12) << nu;
    EXPECT_NEAR(m.shear, eigenvalue(nb.n, shear, nu), 1e-12) << nu;
  }
}

INSTANTIATE_TEST_SUITE_P(Lattices, ShellTable,
                         ::testing::Values(Case{LatticeType::simple_cubic, 1},
                                           Case{LatticeType::simple_cubic, 2},
                                           Case{LatticeType::simple_cubic, 3},
                                           Case{LatticeType::body_centred_cubic, 1},
                                           Case{LatticeType::body_centred_cubic, 2},
                                           Case{LatticeType::body_centred_cubic, 3},
                                           Case{LatticeType::face_centred_cubic, 1},
                                           Case{LatticeType::face_centred_cubic, 2}));

int shells_at(const std::string& bond) {
  const ddem::Scenario sc = ddem::parse_scenario(
      ddem::test::source_path("examples/stability/bcc_plates.yaml"), {"material.bond=" + bond});
  return ddem::lattice_bonding(sc).shells;
}

// The BCC specimen's second neighbours are 0.309 rho apart, the third 1.266 rho, the fourth
// 1.830 rho.
TEST(LatticeBonding, TheGapToleranceSetsTheShells) {
  EXPECT_EQ(shells_at("{enabled: true, gap_tolerance: 1.0e-3}"), 1);
  EXPECT_EQ(shells_at("{enabled: true, gap_tolerance: 0.30}"), 1);
  EXPECT_EQ(shells_at("{enabled: true, gap_tolerance: 0.35}"), 2);
  EXPECT_EQ(shells_at("{enabled: true, gap_tolerance: 1.3}"), 3);
  EXPECT_EQ(shells_at("{enabled: false, gap_tolerance: 1.3}"), 1) << "no bonds: touching only";
  const int beyond = shells_at("{enabled: true, gap_tolerance: 2.0}");
  EXPECT_FALSE(ddem::has_closed_form({LatticeType::body_centred_cubic, beyond}));
  EXPECT_FALSE(ddem::has_closed_form({LatticeType::face_centred_cubic, 3})) << "<211> not tabled";
}

// With second-neighbour bonds a BCC lattice has the six <100> springs of simple cubic on top of
// its own: rho(B) / c = max(1 + nu_p, 7 (1 - 2 nu_p) / 3). The modes cross at nu_p = 4/17; above
// it the limit is Eq. B16's exactly, below it the volumetric mode lowers it (nu_p = 0.01: 0.458).
TEST(LatticeBonding, SecondNeighboursOfTheBodyCentredLattice) {
  const LatticeBonding b{LatticeType::body_centred_cubic, 2};
  EXPECT_EQ(ddem::lattice_limit_formula(b),
            "3 k_n / (pi E_p rho) max(1 + nu_p, 7 (1 - 2 nu_p) / 3)");
  EXPECT_EQ(ddem::lattice_description(b), "body-centred cubic (bonds to the second neighbours)");
  const double pi = 3.14159265358979323846, cross = 4.0 / 17;
  for (double nu : {cross + 1e-3, 0.3, 0.49})
    EXPECT_NEAR(ddem::lattice_x_limit(b, nu), pi / 3 / (1 + nu), 1e-12) << nu;
  EXPECT_LT(ddem::lattice_x_limit(b, cross - 1e-3), pi / 3 / (1 + cross - 1e-3));
  EXPECT_NEAR(ddem::lattice_x_limit(b, 0.01), pi / 7 / 0.98, 1e-12);
  // The nearest-neighbour formula is unchanged.
  EXPECT_EQ(ddem::lattice_limit_formula(LatticeType::body_centred_cubic),
            "3 k_n / (pi E_p rho) max(8 (1 + nu_p) / 9, 4 (1 - 2 nu_p) / 3)");
  EXPECT_EQ(ddem::lattice_limit_formula(LatticeType::face_centred_cubic),
            "3 k_n / (pi E_p rho) max(1 + nu_p, 2 (1 - 2 nu_p))");
}

}  // namespace
