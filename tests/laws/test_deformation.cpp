// Laws of the deformable part (paper Section 3, Eq. 22-31, Appendix A; docs/physics.md sign fix):
// particle stress from contact forces, compliance, deformed overlap and strain energy, against
// closed forms and independent 3x3 / 6x6 matrix computations.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <numbers>
#include <utility>
#include <vector>

#include "ddem/core/particles.hpp"
#include "ddem/laws/deformation.hpp"

namespace ddem::law {
namespace {

using Mat3 = std::array<std::array<double, 3>, 3>;
constexpr double kPi = std::numbers::pi;

Mat3 to_mat(const Sym3& t) {
  return {{{t.xx, t.xy, t.xz}, {t.xy, t.yy, t.yz}, {t.xz, t.yz, t.zz}}};
}

Vec3 unit(const Vec3& v) { return (1.0 / norm(v)) * v; }

void expect_sym_near(const Sym3& a, const Sym3& b, double tol) {
  EXPECT_NEAR(a.xx, b.xx, tol);
  EXPECT_NEAR(a.yy, b.yy, tol);
  EXPECT_NEAR(a.zz, b.zz, tol);
  EXPECT_NEAR(a.xy, b.xy, tol);
  EXPECT_NEAR(a.yz, b.yz, tol);
  EXPECT_NEAR(a.xz, b.xz, tol);
}

// Eq. 22 for a set of (arm, force) pairs.
Sym3 particle_stress(const std::vector<std::pair<Vec3, Vec3>>& contacts, double volume) {
  Sym3 s;
  for (const auto& [arm, f] : contacts) s += stress_contribution(arm, f);
  return (1.0 / volume) * s;
}

// ---------------------------------------------------------------- stress (Eq. 22, A7)

// Two opposite compressive forces f along z at s = +-rho e_z: sigma_zz = -2 f rho / V
// = -3 f / (2 pi rho^2) (Eq. A7, compression negative), every other component zero.
TEST(ParticleStress, AxialPairMatchesEqA7) {
  const double rho = 1e-3, f = 2500.0;
  const double V = sphere_volume(rho);
  const Sym3 s = particle_stress({{{0, 0, rho}, {0, 0, -f}}, {{0, 0, -rho}, {0, 0, f}}}, V);
  const double expected = -3.0 * f / (2.0 * kPi * rho * rho);
  EXPECT_NEAR(s.zz, expected, 1e-12 * std::abs(expected));
  EXPECT_NEAR(s.zz, -2.0 * f * rho / V, 1e-12 * std::abs(expected));
  const double tiny = 1e-15 * std::abs(expected);
  EXPECT_NEAR(s.xx, 0.0, tiny);
  EXPECT_NEAR(s.yy, 0.0, tiny);
  EXPECT_NEAR(s.xy, 0.0, tiny);
  EXPECT_NEAR(s.yz, 0.0, tiny);
  EXPECT_NEAR(s.xz, 0.0, tiny);
}

// Off-axis pair with tangential components (s (x) f not symmetric): the stress is the symmetric
// part of (1/V) sum s (x) f, computed here with full 3x3 matrices (Eq. 23 then symmetrised).
TEST(ParticleStress, OffAxisPairIsSymmetricPartOfEq23) {
  const double rho = 0.8e-3, V = sphere_volume(rho);
  const Vec3 a = unit({1.0, -2.0, 0.5});
  const Vec3 b = unit(cross(a, {0.3, 0.4, 1.0}));
  const double fn = 120.0, ft = 35.0;
  const std::vector<std::pair<Vec3, Vec3>> contacts = {
      {rho * a, -fn * a + ft * b}, {-rho * a, fn * a - ft * b}, {0.5 * rho * b, Vec3{3, -1, 2}}};
  Mat3 m{};
  for (const auto& [arm, f] : contacts)
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) m[i][j] += arm[i] * f[j] / V;
  const Sym3 s = particle_stress(contacts, V);
  const Mat3 sm = to_mat(s);
  double scale = 0;
  for (auto& r : m)
    for (double v : r) scale = std::max(scale, std::abs(v));
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) EXPECT_NEAR(sm[i][j], 0.5 * (m[i][j] + m[j][i]), 1e-13 * scale);
  // The non-symmetric part is really there (the test would not distinguish otherwise).
  EXPECT_GT(std::abs(m[0][1] - m[1][0]), 1e-3 * scale);
  // Closed form of the pair part: -2 fn rho a(x)a / V + ft rho (a(x)b + b(x)a) / V.
  const Sym3 pair = particle_stress({contacts[0], contacts[1]}, V);
  const Sym3 closed =
      (-2.0 * fn * rho / V) * sym_outer(a, a) + (2.0 * ft * rho / V) * sym_outer(a, b);
  expect_sym_near(pair, closed, 1e-13 * scale);
  // A force at the centre (s = 0) contributes nothing (docs/physics.md).
  expect_sym_near(stress_contribution({}, {1e3, 2e3, 3e3}), Sym3{}, 0.0);
}

// ---------------------------------------------------------------- compliance (Eq. 24-26)

// General stress: eps = D sigma with the 6x6 matrix of Eq. 26 (tensor shear, factor (1 + nu)/E),
// and the equivalent tensor form eps = ((1 + nu) sigma - nu tr(sigma) I) / E.
TEST(StrainFromStress, MatchesCompliance6x6) {
  const ParticleElasticity m{2.0e11, 0.33};
  const Sym3 sig{-3.1e8, 1.2e8, -7.5e8, 2.2e8, -0.9e8, 4.4e8};
  const double E = m.E, nu = m.nu;
  const double D[6][6] = {{1, -nu, -nu, 0, 0, 0},  {-nu, 1, -nu, 0, 0, 0},
                          {-nu, -nu, 1, 0, 0, 0},  {0, 0, 0, 1 + nu, 0, 0},
                          {0, 0, 0, 0, 1 + nu, 0}, {0, 0, 0, 0, 0, 1 + nu}};
  const double sv[6] = {sig.xx, sig.yy, sig.zz, sig.xy, sig.yz, sig.xz};
  double ev[6] = {};
  for (int i = 0; i < 6; ++i)
    for (int j = 0; j < 6; ++j) ev[i] += D[i][j] * sv[j] / E;
  const Sym3 eps = strain_from_stress(sig, m);
  const double tol = 1e-13 * 7.5e8 / E;
  expect_sym_near(eps, {ev[0], ev[1], ev[2], ev[3], ev[4], ev[5]}, tol);
  // Tensor shear: eps_xy = (1 + nu) s_xy / E (not the engineering 2 (1 + nu) s_xy / E).
  EXPECT_NEAR(eps.xy, (1 + nu) * sig.xy / E, tol);
  // Tensor form.
  const double tr = sig.xx + sig.yy + sig.zz;
  const Mat3 s3 = to_mat(sig), e3 = to_mat(eps);
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      EXPECT_NEAR(e3[i][j], ((1 + nu) * s3[i][j] - (i == j ? nu * tr : 0.0)) / E, tol);
}

// Uniaxial stress: eps_zz = s/E, lateral -nu s/E (Eq. 26, first three rows).
TEST(StrainFromStress, Uniaxial) {
  const ParticleElasticity m{1.5e11, 0.25};
  const Sym3 eps = strain_from_stress({0, 0, -3e8, 0, 0, 0}, m);
  EXPECT_NEAR(eps.zz, -2e-3, 1e-17);
  EXPECT_NEAR(eps.xx, 0.5e-3, 1e-17);
  EXPECT_NEAR(eps.yy, 0.5e-3, 1e-17);
}

// The inverse law: sigma = 2G eps + lambda tr(eps) I, with 2G = E / (1 + nu) and
// lambda = E nu / ((1 + nu)(1 - 2 nu)) (Lame's constants); a round trip returns the strain.
TEST(StressFromStrain, IsTheInverseOfTheCompliance) {
  const ParticleElasticity m{7.0e10, 0.45};
  const Sym3 eps{-3.1e-4, 1.2e-4, -7.5e-4, 2.2e-4, -0.9e-4, 4.4e-4};
  const Sym3 sig = stress_from_strain(eps, m);
  const double two_g = m.E / (1 + m.nu), lambda = m.E * m.nu / ((1 + m.nu) * (1 - 2 * m.nu));
  const double tr = eps.xx + eps.yy + eps.zz, tol = 1e-13 * m.E * 7.5e-4;
  expect_sym_near(sig,
                  {two_g * eps.xx + lambda * tr, two_g * eps.yy + lambda * tr,
                   two_g * eps.zz + lambda * tr, two_g * eps.xy, two_g * eps.yz, two_g * eps.xz},
                  tol);
  expect_sym_near(strain_from_stress(sig, m), eps, 1e-15 * 7.5e-4);
}

// ---------------------------------------------------------------- deformed overlap (Eq. 29-31)

// docs/physics.md sign: delta_c = delta + rho_i n.eps_i.n + rho_j n.eps_j.n. A particle expanding
// along n (eps = e n(x)n, e > 0) increases the overlap by rho e; a compressed one reduces it.
TEST(DeformedOverlap, ExpansionIncreasesCompressionReducesOverlap) {
  const Vec3 n = unit({0.3, -0.4, 0.8});
  const double rho_i = 1e-3, rho_j = 0.7e-3, delta = 1e-6, e = 2e-4;
  const Sym3 expand = e * sym_outer(n, n), compress = -e * sym_outer(n, n);
  EXPECT_NEAR(deformed_overlap(delta, n, rho_i, expand, rho_j, Sym3{}), delta + rho_i * e, 1e-18);
  EXPECT_NEAR(deformed_overlap(delta, n, rho_i, Sym3{}, rho_j, expand), delta + rho_j * e, 1e-18);
  EXPECT_NEAR(deformed_overlap(delta, n, rho_i, compress, rho_j, compress),
              delta - (rho_i + rho_j) * e, 1e-18);
  EXPECT_GT(deformed_overlap(delta, n, rho_i, expand, rho_j, Sym3{}), delta);
  EXPECT_LT(deformed_overlap(delta, n, rho_i, compress, rho_j, Sym3{}), delta);
  // Strain perpendicular to n (pure lateral) does not change the overlap.
  const Vec3 t = unit(cross(n, {1, 0, 0}));
  EXPECT_NEAR(deformed_overlap(delta, n, rho_i, e * sym_outer(t, t), rho_j, Sym3{}), delta, 1e-18);
}

// General strains and normal: n.eps.n computed independently as sum_ij n_i eps_ij n_j.
TEST(DeformedOverlap, GeneralStrainExactValue) {
  const Vec3 n = unit({-0.6, 0.2, 0.77});
  const Sym3 ei{1e-4, -2e-4, 3e-4, 0.5e-4, -1.5e-4, 2.5e-4};
  const Sym3 ej{-3e-4, 1e-4, 0.2e-4, -0.7e-4, 0.9e-4, -1.1e-4};
  auto nen = [&](const Sym3& e) {
    const Mat3 m = to_mat(e);
    double s = 0;
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) s += n[i] * m[i][j] * n[j];
    return s;
  };
  const double rho_i = 1.1e-3, rho_j = 0.6e-3, delta = -3e-7;
  const double expected = delta + rho_i * nen(ei) + rho_j * nen(ej);
  EXPECT_NEAR(deformed_overlap(delta, n, rho_i, ei, rho_j, ej), expected, 1e-19);
  // Symmetric in the particles and independent of the orientation of n (quadratic in n).
  EXPECT_NEAR(deformed_overlap(delta, -1.0 * n, rho_j, ej, rho_i, ei), expected, 1e-19);
  EXPECT_NEAR(deformed_wall_overlap(delta, n, rho_i, ei), delta + rho_i * nen(ei), 1e-19);
  EXPECT_NEAR(deformed_wall_overlap(delta, -1.0 * n, rho_i, ei), delta + rho_i * nen(ei), 1e-19);
}

// Appendix A with the docs/physics.md sign, internal pair of the column: each particle carries f at
// both poles; with delta = f / k' and k' = k_n k_p / (2 k_n + k_p), k_p = 2 pi E rho / 3 (Eq. A10,
// A12), the deformed overlap gives back k_n delta_c = f exactly.
TEST(DeformedOverlap, AppendixAInternalPairConsistent) {
  const double rho = 1e-3, E = 2e11, kn = 1e8, f = 1e4;
  const ParticleElasticity m{E, 0.33};
  const double V = sphere_volume(rho);
  const Sym3 sig = particle_stress({{{0, 0, rho}, {0, 0, -f}}, {{0, 0, -rho}, {0, 0, f}}}, V);
  const Sym3 eps = strain_from_stress(sig, m);
  const double kp = 2.0 * kPi * E * rho / 3.0;
  const double k1 = kn * kp / (2.0 * kn + kp);
  const double dc = deformed_overlap(f / k1, {0, 0, 1}, rho, eps, rho, eps);
  EXPECT_NEAR(kn * dc, f, 1e-10 * f);
}

// Appendix A, pair with the loaded end particle (force at its centre, one contact): k'' =
// 4 pi E rho k_n / (9 k_n + 4 pi E rho) (Eq. A18 as corrected in docs/physics.md).
TEST(DeformedOverlap, AppendixAEndPairConsistent) {
  const double rho = 1e-3, E = 1.5e11, kn = 1e8, f = 1e4;
  const ParticleElasticity m{E, 0.33};
  const double V = sphere_volume(rho);
  // i: internal particle below (contacts at both poles); j: end particle on top, loaded at its
  // centre (s = 0, no contribution) and pushed up by i at its south pole.
  const Sym3 eps_i = strain_from_stress(
      particle_stress({{{0, 0, rho}, {0, 0, -f}}, {{0, 0, -rho}, {0, 0, f}}}, V), m);
  const Sym3 eps_j =
      strain_from_stress(particle_stress({{{0, 0, -rho}, {0, 0, f}}, {{}, {0, 0, -f}}}, V), m);
  const double k2 = 4.0 * kPi * E * rho * kn / (9.0 * kn + 4.0 * kPi * E * rho);
  const double dc = deformed_overlap(f / k2, {0, 0, 1}, rho, eps_i, rho, eps_j);
  EXPECT_NEAR(kn * dc, f, 1e-10 * f);
}

// ---------------------------------------------------------------- strain energy

// 0.5 V sigma:eps, with sigma:eps = sum_ij s_ij e_ij from full 3x3 matrices.
TEST(ParticleStrainEnergy, GeneralDoubleContraction) {
  const Sym3 sig{-3.1e8, 1.2e8, -7.5e8, 2.2e8, -0.9e8, 4.4e8};
  const Sym3 eps{1e-4, -2e-4, 3e-4, 0.5e-4, -1.5e-4, 2.5e-4};
  const Mat3 s = to_mat(sig), e = to_mat(eps);
  double dd = 0;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) dd += s[i][j] * e[i][j];
  const double V = sphere_volume(1e-3);
  EXPECT_NEAR(particle_strain_energy(V, sig, eps), 0.5 * V * dd, 1e-12 * std::abs(0.5 * V * dd));
}

// Column particle of Appendix A: energy = f^2 / k_p with k_p = 2 pi E rho / 3 (two half-springs
// k_p in series, each storing f^2 / (2 k_p)), for any nu (uniaxial stress).
TEST(ParticleStrainEnergy, ColumnParticleMatchesHalfSprings) {
  const double rho = 1e-3, E = 2.5e11, f = 1e4;
  const double V = sphere_volume(rho);
  for (double nu : {0.0, 0.33, 0.45}) {
    const Sym3 sig = particle_stress({{{0, 0, rho}, {0, 0, -f}}, {{0, 0, -rho}, {0, 0, f}}}, V);
    const Sym3 eps = strain_from_stress(sig, {E, nu});
    const double kp = 2.0 * kPi * E * rho / 3.0;
    EXPECT_NEAR(particle_strain_energy(V, sig, eps), f * f / kp, 1e-12 * f * f / kp) << nu;
  }
}

}  // namespace
}  // namespace ddem::law
