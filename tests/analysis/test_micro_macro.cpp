// Micro-macro relationships (paper Section 4, 5.2): Bagi's strain (Eq. 43) over Qhull's
// Delaunay tetrahedralisation, axial/radial strain and Poisson's ratio (Eq. 56-58), Voigt's
// estimates (Eq. 44-48, 51-52, 59) and the elastic-constant fit, serially.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include "ddem/analysis/bagi_strain.hpp"
#include "ddem/analysis/delaunay.hpp"
#include "ddem/analysis/micro_macro.hpp"

namespace {

using ddem::BagiOptions;
using ddem::BagiStrain;
using ddem::FlatCells;
using ddem::Mat3;
using ddem::Sym3;
using ddem::Vec3;
namespace micro = ddem::micro;

constexpr double kPi = 3.14159265358979323846;

// Deterministic uniform numbers in [0, 1) (splitmix64), the same on every platform.
struct Random {
  std::uint64_t state;
  double operator()() {
    std::uint64_t z = (state += 0x9E3779B97F4A7C15ULL);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    return static_cast<double>((z ^ (z >> 31)) >> 11) * 0x1.0p-53;
  }
};

Vec3 apply(const Mat3& h, const Vec3& x) {
  Vec3 y;
  for (int a = 0; a < 3; ++a) y[a] = h(a, 0) * x.x + h(a, 1) * x.y + h(a, 2) * x.z;
  return y;
}

Mat3 example_gradient() {
  Mat3 h;
  const double v[3][3] = {
      {1.0e-3, 2.5e-4, -4.0e-4}, {-1.5e-4, -2.0e-3, 3.0e-4}, {6.0e-4, -7.0e-4, 5.0e-4}};
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 3; ++b) h(a, b) = v[a][b];
  return h;
}

double max_abs(const Mat3& g) {
  double m = 0;
  for (const auto& row : g.m)
    for (double e : row) m = std::max(m, std::abs(e));
  return m;
}

double max_abs_diff(const Sym3& a, const Sym3& b) {
  return std::max({std::abs(a.xx - b.xx), std::abs(a.yy - b.yy), std::abs(a.zz - b.zz),
                   std::abs(a.xy - b.xy), std::abs(a.yz - b.yz), std::abs(a.xz - b.xz)});
}

double max_abs_diff(const Mat3& a, const Mat3& b) {
  double m = 0;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) m = std::max(m, std::abs(a(i, j) - b(i, j)));
  return m;
}

// n^3 simple-cubic lattice of spacing s, lowest corner at `origin`.
std::vector<Vec3> lattice(int n, double s, const Vec3& origin) {
  std::vector<Vec3> p;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j)
      for (int k = 0; k < n; ++k) p.push_back(origin + Vec3{s * i, s * j, s * k});
  return p;
}

std::vector<Vec3> random_points(std::size_t n, Random& rng) {
  std::vector<Vec3> p(n);
  // A 10 mm x 8 mm x 12 mm box away from the origin (tests translation invariance too).
  for (auto& x : p) x = Vec3{0.05, -0.02, 0.3} + Vec3{1e-2 * rng(), 8e-3 * rng(), 1.2e-2 * rng()};
  return p;
}

std::vector<Vec3> affine_field(const std::vector<Vec3>& x0, const Mat3& h) {
  std::vector<Vec3> u(x0.size());
  for (std::size_t i = 0; i < x0.size(); ++i) u[i] = apply(h, x0[i]);
  return u;
}

// ---- Qhull tetrahedralisation ----

TEST(Delaunay, LatticeTilesTheBoxWithFlatGlueCells) {
  const auto p = lattice(5, 2e-3, {0.1, -0.3, 5.0});
  const ddem::Tetrahedralisation t = ddem::delaunay_tetrahedra(p);
  EXPECT_NEAR(t.volume, std::pow(8e-3, 3), 1e-12 * std::pow(8e-3, 3));
  EXPECT_EQ(t.n_unused_points, 0u);
  // Co-spherical cubes: Qt splits them and glues differently split squares with flat cells.
  EXPECT_GT(t.n_flat, 0u);
  EXPECT_EQ(t.flat.size(), t.tets.size());
  for (std::size_t k = 0; k < t.size(); ++k) {
    const auto& v = t.tets[k];
    const double six_v = dot(p[v[1]] - p[v[0]], cross(p[v[2]] - p[v[0]], p[v[3]] - p[v[0]]));
    if (!t.flat[k]) {
      EXPECT_GT(six_v, 0.0) << "cell " << k << " not positively oriented";
    }
  }
}

TEST(Delaunay, RandomPointsHaveNoFlatCells) {
  Random rng{7};
  const auto p = random_points(1000, rng);
  const ddem::Tetrahedralisation t = ddem::delaunay_tetrahedra(p);
  EXPECT_EQ(t.n_flat, 0u);
  EXPECT_EQ(t.n_unused_points, 0u);
  // Euler-type count for a 3D Delaunay triangulation of n random points: about 6.5 n cells.
  EXPECT_GT(t.size(), 5u * p.size());
  EXPECT_LT(t.volume, 1e-2 * 8e-3 * 1.2e-2);  // the hull is inside the box
  EXPECT_GT(t.volume, 0.85 * 1e-2 * 8e-3 * 1.2e-2);
}

TEST(Delaunay, RejectsTooFewOrCoplanarPoints) {
  EXPECT_THROW(ddem::delaunay_tetrahedra({{0, 0, 0}, {1, 0, 0}, {0, 1, 0}}), std::runtime_error);
  std::vector<Vec3> plane;
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j) plane.push_back({1.0 * i, 1.0 * j, 0.0});
  EXPECT_THROW(ddem::delaunay_tetrahedra(plane), std::runtime_error);
}

// ---- Bagi strain ----

TEST(BagiStrain, AffineFieldOnRandomPointsGivesItsGradient) {
  Random rng{11};
  const auto x0 = random_points(800, rng);
  const BagiStrain bagi(x0);
  const Mat3 h = example_gradient();
  const auto u = affine_field(x0, h);
  const Mat3 g = bagi.displacement_gradient(u);
  EXPECT_LE(max_abs_diff(g, h), 1e-12 * max_abs(h));
  EXPECT_LE(max_abs_diff(bagi.strain(u), ddem::symmetric_part(h)), 1e-12 * max_abs(h));
  EXPECT_EQ(bagi.n_flat_cells(), 0u);
}

TEST(BagiStrain, AffineFieldOnLatticeGivesItsGradientWithOrWithoutFlatCells) {
  const auto x0 = lattice(6, 2e-3, {-5e-3, -5e-3, 0.0});
  const Mat3 h = example_gradient();
  const auto u = affine_field(x0, h);
  for (FlatCells mode : {FlatCells::include, FlatCells::skip}) {
    BagiOptions opt;
    opt.flat_cells = mode;
    const BagiStrain bagi(x0, opt);
    ASSERT_GT(bagi.n_flat_cells(), 0u);
    EXPECT_EQ(bagi.n_flat_used(), mode == FlatCells::include ? bagi.n_flat_cells() : 0u);
    EXPECT_NEAR(bagi.volume(), 1e-6, 1e-12 * 1e-6);
    EXPECT_LE(max_abs_diff(bagi.displacement_gradient(u), h), 1e-12 * max_abs(h));
    EXPECT_LE(max_abs_diff(bagi.strain(u), ddem::symmetric_part(h)), 1e-12 * max_abs(h));
  }
}

TEST(BagiStrain, RigidRotationGivesNoStrainToFirstOrder) {
  Random rng{5};
  const auto x0 = random_points(500, rng);
  const BagiStrain bagi(x0);
  // Infinitesimal rotation u = w x X: a skew gradient, zero strain up to round-off.
  const Vec3 w{3e-4, -1e-4, 2e-4};
  std::vector<Vec3> u(x0.size());
  for (std::size_t i = 0; i < x0.size(); ++i) u[i] = cross(w, x0[i]);
  const Mat3 g = bagi.displacement_gradient(u);
  EXPECT_NEAR(g(1, 0), w.z, 1e-12 * norm(w));
  EXPECT_NEAR(g(0, 2), w.y, 1e-12 * norm(w));
  EXPECT_LE(frobenius(bagi.strain(u)), 1e-12 * norm(w));
  // Finite rotation by theta about the unit axis a: u = (R - I) X, whose symmetric part is
  // (cos theta - 1)(I - a a), second order in theta.
  const double theta = 1e-4;
  const Vec3 a = (1.0 / norm(Vec3{1, 2, 2})) * Vec3{1, 2, 2};
  for (std::size_t i = 0; i < x0.size(); ++i) {
    const Vec3 x = x0[i] - x0[0];  // Rodrigues, about the point x0[0]
    const Vec3 rx =
        std::cos(theta) * x + std::sin(theta) * cross(a, x) + (1 - std::cos(theta)) * dot(a, x) * a;
    u[i] = rx - x;
  }
  const Sym3 e = bagi.strain(u);
  const double c = std::cos(theta) - 1;
  const Sym3 expected{c * (1 - a.x * a.x), c * (1 - a.y * a.y), c * (1 - a.z * a.z),
                      -c * a.x * a.y,      -c * a.y * a.z,      -c * a.x * a.z};
  // The displacements rx - x carry round-off of ~1e-18 m over cells of ~1 mm: allow 1e-14.
  EXPECT_LE(max_abs_diff(e, expected), 1e-10 * theta);
  EXPECT_LE(frobenius(e), theta * theta);
}

// The sum over a conforming tiling telescopes to the boundary: a field that vanishes at every
// hull node has zero average gradient. On a lattice this needs the flat glue cells.
TEST(BagiStrain, InteriorOnlyFieldAveragesToZeroOnlyWithFlatCells) {
  const int n = 6;
  const double s = 1e-3;
  const auto x0 = lattice(n, s, {0, 0, 0});
  Random rng{3};
  std::vector<Vec3> u(x0.size());
  double umax = 0;
  for (std::size_t i = 0; i < x0.size(); ++i) {
    const Vec3& x = x0[i];
    bool boundary = false;
    for (int k = 0; k < 3; ++k) boundary = boundary || x[k] < 0.5 * s || x[k] > (n - 1.5) * s;
    if (boundary) continue;
    u[i] = 1e-5 * Vec3{rng() - 0.5, rng() - 0.5, rng() - 0.5};
    umax = std::max(umax, norm(u[i]));
  }
  ASSERT_GT(umax, 0.0);
  const double scale = umax / s;  // typical cell gradient
  BagiOptions skip;
  skip.flat_cells = FlatCells::skip;
  const Mat3 with = BagiStrain(x0).displacement_gradient(u);
  const Mat3 without = BagiStrain(x0, skip).displacement_gradient(u);
  EXPECT_LE(max_abs(with), 1e-12 * scale);
  EXPECT_GT(max_abs(without), 1e-6 * scale) << "flat cells made no difference";
}

TEST(BagiStrain, InnerRegionExcludesTheBoundaryLayer) {
  // Affine inside, arbitrary on the outer layer of nodes; the region keeps the cells of the
  // inner cubes [1, 4]^3 (in units of the spacing), whose nodes are all inner.
  const int n = 6;
  const double s = 1e-3;
  const auto x0 = lattice(n, s, {0, 0, 0});
  const Mat3 h = example_gradient();
  Random rng{9};
  std::vector<Vec3> u = affine_field(x0, h);
  for (std::size_t i = 0; i < x0.size(); ++i) {
    bool boundary = false;
    for (int k = 0; k < 3; ++k)
      boundary = boundary || x0[i][k] < 0.5 * s || x0[i][k] > (n - 1.5) * s;
    if (boundary) u[i] += 1e-5 * Vec3{rng() - 0.5, rng() - 0.5, rng() - 0.5};
  }
  BagiOptions inner;
  inner.region = [&](const Vec3& c) {
    return c.x > s && c.x < 4 * s && c.y > s && c.y < 4 * s && c.z > s && c.z < 4 * s;
  };
  const BagiStrain restricted(x0, inner), whole(x0);
  EXPECT_NEAR(restricted.volume(), 27 * s * s * s, 1e-12 * 27 * s * s * s);
  EXPECT_LE(max_abs_diff(restricted.displacement_gradient(u), h), 1e-12 * max_abs(h));
  EXPECT_GT(max_abs_diff(whole.displacement_gradient(u), h), 1e-3 * max_abs(h));
  BagiOptions empty;
  empty.region = [](const Vec3&) { return false; };
  EXPECT_THROW(BagiStrain(x0, empty), std::runtime_error);
  EXPECT_THROW(whole.displacement_gradient(std::vector<Vec3>(3)), std::invalid_argument);
}

// ---- Eq. 55-58 ----

TEST(MicroMacro, AxialRadialStrainAndPoissonRatio) {
  const micro::AxialRadialStrain e = micro::axial_radial_strain({1e-4, 3e-4, -1e-3, 5e-5, 0, 0});
  EXPECT_DOUBLE_EQ(e.axial, -1e-3);
  EXPECT_DOUBLE_EQ(e.radial, 2e-4);
  EXPECT_DOUBLE_EQ(e.poisson, 0.2);
  EXPECT_TRUE(std::isnan(micro::axial_radial_strain({1e-4, 1e-4, 0, 0, 0, 0}).poisson));
  EXPECT_DOUBLE_EQ(micro::axial_strain_from_shortening(1e-4, 0.05), -2e-3);
  // Section 5.2: D = 50 mm, A = pi D^2 / 4 = 0.001963495 m^2.
  EXPECT_NEAR(1.0 / micro::uniaxial_stress(1.0, 0.05), 0.001963495, 5e-10);
  EXPECT_DOUBLE_EQ(micro::uniaxial_stress(-2.0, 0.05), -2.0 / (0.25 * kPi * 0.0025));
}

// ---- Voigt (Eq. 44-48, 51-52, 59) ----

TEST(Voigt, PoissonRatioEq45) {
  EXPECT_DOUBLE_EQ(micro::voigt_poisson_ratio(0.0), 0.25);
  EXPECT_DOUBLE_EQ(micro::voigt_poisson_ratio(1.0), 0.0);
  EXPECT_DOUBLE_EQ(micro::voigt_poisson_ratio(0.1), 0.9 / 4.1);
  EXPECT_DOUBLE_EQ(micro::voigt_poisson_ratio(2.0), -1.0 / 6.0);  // negative beyond k_t = k_n
  EXPECT_DOUBLE_EQ(micro::voigt_phi_nu(0.4), 0.6 / 4.4);
}

TEST(Voigt, YoungsModulusEq44And48AgreeForSimpleCubic) {
  // Simple cubic of touching spheres rho = 1 mm: per particle 3 contacts in (2 rho)^3, n_c = 6,
  // e = 1 - pi/6. By hand: E = k_n / (2 rho) * (2 + 3 r) / (4 + r) = 5e10 * 2.3 / 4.1 Pa.
  const double kn = 1e8, rho = 1e-3, r = 0.1, e = 1 - kPi / 6;
  const double hand = 5e10 * 23.0 / 41.0;
  EXPECT_NEAR(micro::voigt_youngs_modulus(kn, r, 3.0, 8 * rho * rho * rho, rho * rho), hand,
              1e-12 * hand);
  EXPECT_NEAR(micro::voigt_youngs_modulus_packing(kn, r, 6.0, e, rho), hand, 1e-12 * hand);
  EXPECT_NEAR(micro::volume_from_porosity(1.0, rho, e), 8e-9, 1e-12 * 8e-9);
  EXPECT_DOUBLE_EQ(micro::coordination_number(3.0, 1.0), 6.0);
  // Eq. 51: the dimensionless modulus of Eq. 48 is Voigt's Phi_E for any packing.
  for (double rr : {0.0, 0.3, 1.0}) {
    const double E = micro::voigt_youngs_modulus_packing(kn, rr, 9.7, 0.25, rho);
    EXPECT_NEAR(micro::dimensionless_youngs_modulus(E, rho, kn, 9.7, 0.25), micro::voigt_phi_E(rr),
                1e-14);
  }
  EXPECT_NEAR(micro::voigt_phi_E(0.0), 1.0 / (4.0 * kPi), 1e-16);
  EXPECT_NEAR(micro::voigt_phi_E(1.0), 1.0 / (2.0 * kPi), 1e-16);
}

TEST(Voigt, PaperTable2Numbers) {
  // Eq. 46 with Table 2: n_c = 2 N_c / N_p.
  EXPECT_NEAR(micro::coordination_number(53790, 11118), 9.676201, 5e-7);
  EXPECT_NEAR(micro::coordination_number(147527, 28811), 10.241019, 5e-7);
  // Eq. 59: <rho^2> = mean^2 + SD^2 (population SD) reproduces the values quoted in Section 5.2
  // from Table 2's mean and SD.
  EXPECT_NEAR(1.116637e-3 * 1.116637e-3 + 0.240521e-3 * 0.240521e-3, 1.30473e-6, 5e-12);
  EXPECT_NEAR(0.824765e-3 * 0.824765e-3 + 0.143870e-3 * 0.143870e-3, 7.00936e-7, 5e-13);
  EXPECT_DOUBLE_EQ(micro::mean_square_radius({1.0, 2.0, 3.0}), 14.0 / 3.0);
  EXPECT_DOUBLE_EQ(micro::mean_radius({1.0, 2.0, 3.0}), 2.0);
  EXPECT_THROW(micro::mean_square_radius({}), std::invalid_argument);
  // Eq. 44 for specimen 1 (N_c = 53790, cylinder D = H = 50 mm, k_n = 35 MN/m, k_t/k_n = 0.1)
  // with <rho^2> = 1.30473e-6 m^2, by hand: 4 * 53790 * 1.30473e-6 * 35e6 / (3 * V) * 2.3/4.1.
  const double V = 0.25 * kPi * 0.05 * 0.05 * 0.05;
  const double hand = 4 * 53790 * 1.30473e-6 * 35e6 / (3 * V) * (2.3 / 4.1);
  EXPECT_NEAR(micro::voigt_youngs_modulus(35e6, 0.1, 53790, V, 1.30473e-6), hand, 1e-12 * hand);
  EXPECT_NEAR(hand, 1.8714e10, 1e-4 * 1.8714e10);
}

// ---- least-squares fit ----

TEST(ElasticFit, LinearFitHandExample) {
  const micro::LinearFit f = micro::linear_fit({0, 1, 2, 3}, {1, 3, 2, 5});
  EXPECT_DOUBLE_EQ(f.slope, 1.1);
  EXPECT_NEAR(f.intercept, 1.1, 1e-15);
  EXPECT_NEAR(f.correlation, 5.5 / std::sqrt(5.0 * 8.75), 1e-15);
  EXPECT_EQ(f.n, 4u);
  EXPECT_THROW(micro::linear_fit({1.0}, {2.0}), std::invalid_argument);
  EXPECT_THROW(micro::linear_fit({1.0, 1.0}, {2.0, 3.0}), std::invalid_argument);
  EXPECT_THROW(micro::linear_fit({1.0, 2.0}, {2.0}), std::invalid_argument);
}

// A synthetic compression record: linear with E, nu up to |eps_a| = 1e-3, then softening (the
// fit range must exclude it), plus uniform noise.
struct Record {
  std::vector<double> axial, radial, stress;
};

Record synthetic(double E, double nu, double noise_stress, double noise_strain, Random& rng) {
  Record r;
  for (int i = 0; i <= 300; ++i) {
    const double ea = -1.5e-3 * i / 300.0;
    const double beyond = std::max(0.0, -ea - 1e-3);  // softening past 1e-3
    r.axial.push_back(ea);
    r.stress.push_back(E * ea + 0.7 * E * beyond + 1e5 + noise_stress * (2 * rng() - 1));
    r.radial.push_back(-nu * ea + 3 * beyond + noise_strain * (2 * rng() - 1));
  }
  return r;
}

TEST(ElasticFit, RecoversExactSlopesWithoutNoise) {
  Random rng{1};
  const Record r = synthetic(2.5e10, 0.21, 0, 0, rng);
  const micro::ElasticFit f =
      micro::fit_elastic_constants(r.axial, r.radial, r.stress, -1.97e-4, -9.03e-4);
  EXPECT_NEAR(f.E, 2.5e10, 1e-10 * 2.5e10);
  EXPECT_NEAR(f.nu, 0.21, 1e-10);
  EXPECT_NEAR(f.stress_strain.correlation, 1.0, 1e-12);
  EXPECT_NEAR(f.stress_strain.intercept, 1e5, 1e-6 * 1e5);
  EXPECT_EQ(f.stress_strain.n, 141u);  // samples i = 40 .. 180
  // Over the whole record the softening tail biases the slope: the range matters.
  const micro::ElasticFit all =
      micro::fit_elastic_constants(r.axial, r.radial, r.stress, 0, -1.5e-3);
  EXPECT_GT(std::abs(all.E - 2.5e10), 0.05 * 2.5e10);
}

TEST(ElasticFit, RecoversSlopesWithinTheNoiseBound) {
  Random rng{2};
  const double E = 2.5e10, nu = 0.21;
  // Noise amplitudes: 2% of the stress range and 2% of the lateral strain range in the window.
  const double ns = 0.02 * E * 7e-4, ne = 0.02 * nu * 7e-4;
  const Record r = synthetic(E, nu, ns, ne, rng);
  const micro::ElasticFit f =
      micro::fit_elastic_constants(r.axial, r.radial, r.stress, -2e-4, -9e-4);
  // Standard error of a least-squares slope: sigma / (sqrt(n) sd(x)); uniform noise of
  // amplitude a has sigma = a / sqrt(3); x uniform over 7e-4 has sd = 7e-4 / sqrt(12).
  const double n = static_cast<double>(f.stress_strain.n), sdx = 7e-4 / std::sqrt(12.0);
  const double se_E = ns / std::sqrt(3.0) / (std::sqrt(n) * sdx);
  const double se_nu = ne / std::sqrt(3.0) / (std::sqrt(n) * sdx);
  EXPECT_NEAR(f.E, E, 4 * se_E);
  EXPECT_NEAR(f.nu, nu, 4 * se_nu);
  EXPECT_LT(f.stress_strain.correlation, 1.0);
  EXPECT_GT(f.stress_strain.correlation, 0.999);
  EXPECT_GT(se_E, 1e-4 * E);  // the noise is not negligible: the bound is a real test
}

TEST(ElasticFit, RejectsBadInput) {
  EXPECT_THROW(micro::fit_elastic_constants({0, -1e-4}, {0}, {0, 1}, 0, -1), std::invalid_argument);
  EXPECT_THROW(micro::fit_elastic_constants({0, -1e-4, -2e-4}, {0, 0, 0}, {0, 1, 2}, -1.5e-4, -1),
               std::invalid_argument);
}

}  // namespace
