// Contact laws of the standard DEM part (paper Section 2.2, Eq. 9-21; docs/physics.md conventions):
// critical damping, the frictional and bonded normal/tangential laws, bond failure, Coulomb cap,
// non-viscous damping and the stored elastic energy, each against closed-form values.
#include <gtest/gtest.h>

#include <cmath>

#include "ddem/laws/contact_laws.hpp"

namespace ddem::law {
namespace {

constexpr double kRel = 1e-12;  // relative tolerance of closed-form comparisons (rounding only)

void expect_vec_near(const Vec3& a, const Vec3& b, double tol) {
  EXPECT_NEAR(a.x, b.x, tol);
  EXPECT_NEAR(a.y, b.y, tol);
  EXPECT_NEAR(a.z, b.z, tol);
}

Vec3 unit(const Vec3& v) { return (1.0 / norm(v)) * v; }

// A generic oblique normal and two tangents spanning its contact plane.
const Vec3 kN = unit({1.0, 2.0, 2.0});
const Vec3 kT1 = unit(cross(kN, {0.0, 0.0, 1.0}));
const Vec3 kT2 = cross(kN, kT1);

ContactParams params() {
  ContactParams p;
  p.kn = 2.0e6;
  p.kt = 5.0e5;
  p.cn = 40.0;
  p.ct = 7.0;
  p.mu = 0.4;
  return p;
}

// ---------------------------------------------------------------- critical damping (Eq. 19)

// Eq. 19: c_cr = 2 sqrt(m_i m_j k / (m_i + m_j)); m_i = 2, m_j = 3, k = 5 gives 2 sqrt(6).
TEST(CriticalDamping, PairFormula) {
  EXPECT_NEAR(critical_damping(2.0, 3.0, 5.0), 2.0 * std::sqrt(6.0), kRel * 2.0 * std::sqrt(6.0));
  const double mi = 1.3e-5, mj = 4.1e-5, k = 1e8;
  const double expected = 2.0 * std::sqrt(mi * mj * k / (mi + mj));
  EXPECT_NEAR(critical_damping(mi, mj, k), expected, kRel * expected);
}

// Rigid wall (m_j -> infinity in Eq. 19): 2 sqrt(m k); the pair formula tends to it.
TEST(CriticalDamping, WallFormulaAndLimit) {
  const double m = 4.0e-5, k = 1e7;
  EXPECT_NEAR(critical_damping_wall(m, k), 2.0 * std::sqrt(m * k), kRel * 2.0 * std::sqrt(m * k));
  EXPECT_NEAR(critical_damping_wall(4.0, 9.0), 12.0, kRel * 12.0);
  // 1 + m/M correction: relative difference ~ m / (2 M) = 5e-13 for M = 1e12 m.
  EXPECT_NEAR(critical_damping(m, 1e12 * m, k), critical_damping_wall(m, k),
              1e-11 * critical_damping_wall(m, k));
}

// Equal masses m: Eq. 19 reduces to 2 sqrt(m k / 2) = sqrt(2 m k).
TEST(CriticalDamping, EqualMasses) {
  const double m = 4.147e-5, k = 1e8;
  EXPECT_NEAR(critical_damping(m, m, k), std::sqrt(2.0 * m * k), kRel * std::sqrt(2.0 * m * k));
}

// ---------------------------------------------------------------- frictional contact

// Eq. 9, 11, 15: f_n = k_n delta_c - c_n v_rn; force on i = -f_n n + f_t with
// f_t = k_t dt v_rt + c_t v_rt for a fresh spring (Eq. 10, 14, 16) below the Coulomb limit.
TEST(FrictionalContact, NormalAndTangentialForceClosedForm) {
  ContactParams p = params();
  p.mu = 1e6;  // never sliding
  ContactKinematics k;
  k.n = kN;
  k.delta_c = 1.5e-5;
  k.delta_c_free = k.delta_c;
  const double v_rn = -0.03;
  const Vec3 v_rt = 0.02 * kT1 - 0.05 * kT2;
  k.v_rel = v_rn * kN + v_rt;
  k.dt = 1e-7;
  Vec3 f_te{};
  const ContactForce f = frictional_contact(p, k, f_te);
  const double fn = p.kn * k.delta_c - p.cn * v_rn;
  const Vec3 fte_expected = (p.kt * k.dt) * v_rt;
  const Vec3 ft = fte_expected + p.ct * v_rt;
  EXPECT_TRUE(f.active);
  EXPECT_FALSE(f.sliding);
  EXPECT_FALSE(f.broke);
  EXPECT_NEAR(f.fn, fn, kRel * std::abs(fn));
  EXPECT_NEAR(f.fn_elastic, p.kn * k.delta_c, kRel * p.kn * k.delta_c);
  expect_vec_near(f_te, fte_expected, 1e-14);
  expect_vec_near(f.force_i, ft - fn * kN, 1e-12);
  // Compression pushes i away from j: the normal component of the force on i is -f_n < 0.
  EXPECT_LT(dot(f.force_i, kN), 0.0);
}

// Open contact (delta_c <= 0): no force, inactive, spring reset (Section 2.2: contact lost).
TEST(FrictionalContact, OpenContactGivesZeroForceAndResetsSpring) {
  const ContactParams p = params();
  for (double delta_c : {0.0, -1e-6}) {
    ContactKinematics k;
    k.n = kN;
    k.delta_c = delta_c;
    k.delta_c_free = delta_c;
    k.v_rel = -0.1 * kN + 0.3 * kT1;
    k.dt = 1e-7;
    Vec3 f_te = 2.0 * kT2;
    const ContactForce f = frictional_contact(p, k, f_te);
    EXPECT_FALSE(f.active) << delta_c;
    EXPECT_EQ(f.fn, 0.0);
    EXPECT_EQ(f.force_i, Vec3{});
    EXPECT_EQ(f_te, Vec3{});
  }
}

// Eq. 15 sign: approaching (v_rn < 0) adds c_n |v_rn| of compression, separating removes it.
TEST(FrictionalContact, DampingSign) {
  ContactParams p = params();
  p.kt = 0;
  p.ct = 0;
  ContactKinematics k;
  k.n = kN;
  k.delta_c = 1e-5;
  k.delta_c_free = k.delta_c;
  k.dt = 1e-7;
  const double elastic = p.kn * k.delta_c;
  Vec3 f_te{};
  k.v_rel = -0.1 * kN;
  const ContactForce approach = frictional_contact(p, k, f_te);
  EXPECT_NEAR(approach.fn, elastic + p.cn * 0.1, kRel * elastic);
  EXPECT_GT(approach.fn, approach.fn_elastic);
  k.v_rel = 0.1 * kN;
  const ContactForce separate = frictional_contact(p, k, f_te);
  EXPECT_NEAR(separate.fn, elastic - p.cn * 0.1, kRel * elastic);
  EXPECT_LT(separate.fn, separate.fn_elastic);
}

// Eq. 13-14: the spring is incremented by k_t v_rt dt on top of the rotated old spring; only the
// tangential part of v_rel enters.
TEST(FrictionalContact, TangentialIncrementAddsToOldSpring) {
  ContactParams p = params();
  p.mu = 1e6;
  ContactKinematics k;
  k.n = kN;
  k.delta_c = 1e-5;
  k.delta_c_free = k.delta_c;
  const Vec3 v_rt = 0.4 * kT1 + 0.1 * kT2;
  k.v_rel = -0.7 * kN + v_rt;  // large (approaching) normal part must not enter the spring
  k.dt = 2e-7;
  const Vec3 old = 0.3 * kT1 - 0.2 * kT2;  // already in the contact plane: rotation is identity
  Vec3 f_te = old;
  frictional_contact(p, k, f_te);
  expect_vec_near(f_te, old + (p.kt * k.dt) * v_rt, 1e-14);
  // Second call with the same velocity: a further increment.
  frictional_contact(p, k, f_te);
  expect_vec_near(f_te, old + (2.0 * p.kt * k.dt) * v_rt, 1e-14);
}

// ---------------------------------------------------------------- rotation of the spring (Eq. 13)

// rotate_to_contact_plane keeps |f| and removes the component along the new normal.
TEST(RotateToContactPlane, KeepsMagnitudeRemovesNormalComponent) {
  const Vec3 f_old{3.0, -1.0, 2.0};
  for (const Vec3& n : {kN, unit({0.2, -0.9, 0.1}), unit({-1.0, 0.0, 1e-3})}) {
    const Vec3 f = rotate_to_contact_plane(f_old, n);
    EXPECT_NEAR(norm(f), norm(f_old), kRel * norm(f_old));
    EXPECT_NEAR(dot(f, n), 0.0, 1e-14 * norm(f_old));
    // Same direction as the projection (a rescaled projection, not an arbitrary vector).
    const Vec3 proj = f_old - dot(f_old, n) * n;
    expect_vec_near(f, (norm(f_old) / norm(proj)) * proj, 1e-13);
  }
  EXPECT_EQ(rotate_to_contact_plane({}, kN), Vec3{});
  // Spring parallel to the normal has no tangential direction left: zero.
  EXPECT_EQ(rotate_to_contact_plane(2.0 * kN, kN), Vec3{});
}

// Rotation of n = e_z by theta about e_y (in the plane of n and f_te = F e_x): the rotated spring
// is the rigidly rotated F (cos th, 0, -sin th) to O(theta^2) (here even exactly).
TEST(RotateToContactPlane, InPlaneSmallRotationMatchesRigidRotation) {
  const double F = 5.0;
  for (double th : {1e-2, 1e-3, 1e-4}) {
    const Vec3 n1{std::sin(th), 0.0, std::cos(th)};
    const Vec3 rigid = F * Vec3{std::cos(th), 0.0, -std::sin(th)};
    const Vec3 f = rotate_to_contact_plane(F * Vec3{1, 0, 0}, n1);
    EXPECT_LE(norm(f - rigid), F * th * th) << th;
  }
}

// Out-of-plane spring component: f_te = F (cos phi, sin phi, 0), same rotation. The projection
// gives F (cos phi cos^2 th, sin phi, -cos phi sin th cos th) (renormalised) against the rigid
// F (cos phi cos th, sin phi, -cos phi sin th): the error is second order in theta
// (halving theta divides it by ~4).
TEST(RotateToContactPlane, GeneralSmallRotationIsSecondOrder) {
  const double F = 5.0, phi = 0.7;
  const Vec3 f0 = F * Vec3{std::cos(phi), std::sin(phi), 0.0};
  auto error = [&](double th) {
    const Vec3 n1{std::sin(th), 0.0, std::cos(th)};
    const Vec3 rigid =
        F * Vec3{std::cos(phi) * std::cos(th), std::sin(phi), -std::cos(phi) * std::sin(th)};
    return norm(rotate_to_contact_plane(f0, n1) - rigid);
  };
  for (double th : {4e-2, 1e-2, 2.5e-3}) {
    const double e = error(th);
    EXPECT_LE(e, F * th * th) << th;
    EXPECT_GT(e, 0.01 * F * th * th) << th;  // truly second order, not exact
    const double ratio = error(0.5 * th) / e;
    EXPECT_NEAR(ratio, 0.25, 0.02) << th;
  }
}

// ---------------------------------------------------------------- bonded contact (Eq. 20-21)

ContactKinematics static_kin(double delta_c, double delta_c_free) {
  ContactKinematics k;
  k.n = kN;
  k.delta_c = delta_c;
  k.delta_c_free = delta_c_free;
  k.dt = 1e-7;
  return k;
}

// An intact bond carries tension: delta_c < 0 gives f_n = k_n delta_c < 0 and the force on i
// points along +n (towards j) with magnitude k_n |delta_c|.
TEST(BondedContact, CarriesTension) {
  ContactParams p = params();
  const BondStrength s;  // unbreakable
  const ContactKinematics k = static_kin(-2e-5, -2e-5);
  Vec3 f_te{};
  const ContactForce f = bonded_contact(p, s, k, f_te);
  EXPECT_TRUE(f.active);
  EXPECT_FALSE(f.broke);
  EXPECT_NEAR(f.fn, p.kn * k.delta_c, kRel * p.kn * 2e-5);
  EXPECT_LT(f.fn, 0.0);
  EXPECT_GT(dot(f.force_i, kN), 0.0);
  expect_vec_near(f.force_i, (p.kn * 2e-5) * kN, 1e-12);
}

// Bonded normal force with damping and tangential spring, same closed form as Eq. 9-16, and no
// Coulomb limit on an intact bond (mu = 0 must not cap f_t).
TEST(BondedContact, ClosedFormWithoutFrictionLimit) {
  ContactParams p = params();
  p.mu = 0.0;
  const BondStrength s;
  ContactKinematics k = static_kin(3e-6, 3e-6);
  const Vec3 v_rt = 0.2 * kT1 + 0.3 * kT2;
  k.v_rel = -0.05 * kN + v_rt;
  Vec3 f_te = 0.5 * kT2;
  const ContactForce f = bonded_contact(p, s, k, f_te);
  const double fn = p.kn * k.delta_c + p.cn * 0.05;
  const Vec3 fte = 0.5 * kT2 + (p.kt * k.dt) * v_rt;
  EXPECT_FALSE(f.sliding);
  EXPECT_NEAR(f.fn, fn, kRel * fn);
  expect_vec_near(f_te, fte, 1e-14);
  expect_vec_near(f.force_i, fte + p.ct * v_rt - fn * kN, 1e-12);
}

// Eq. 20: the bond breaks when the tensile force reaches phi_n: at -f_n = phi_n (1 - 1e-9) it
// holds, at exactly phi_n and at phi_n (1 + 1e-9) it breaks. Exact binary values k_n = 1024,
// delta_c = -0.125 give -f_n = 128 exactly.
TEST(BondedContact, TensileFailureThreshold) {
  ContactParams p;
  p.kn = 1024.0;
  BondStrength s;
  s.normal = 128.0;
  Vec3 f_te{};
  {
    const ContactForce f = bonded_contact(p, s, static_kin(-0.125 * (1 - 1e-9), -1.0), f_te);
    EXPECT_FALSE(f.broke);
    EXPECT_TRUE(f.active);
    EXPECT_LT(f.fn, 0.0);
  }
  for (double scale : {1.0, 1.0 + 1e-9}) {
    const ContactForce f = bonded_contact(p, s, static_kin(-0.125 * scale, -1.0), f_te);
    EXPECT_TRUE(f.broke) << scale;
    // Broken with an open free overlap: no force (compression only after breaking).
    EXPECT_FALSE(f.active) << scale;
    EXPECT_EQ(f.force_i, Vec3{}) << scale;
  }
}

// Eq. 21: the bond breaks when |f_t| reaches phi_t (just below: holds; just above: breaks).
TEST(BondedContact, ShearFailureThreshold) {
  ContactParams p = params();
  p.cn = 0;
  BondStrength s;
  s.shear = 10.0;
  const ContactKinematics k = static_kin(1e-6, 1e-6);  // v_rel = 0: f_t = rotated old spring
  {
    Vec3 f_te = (10.0 * (1 - 1e-9)) * kT1;
    const ContactForce f = bonded_contact(p, s, k, f_te);
    EXPECT_FALSE(f.broke);
    EXPECT_NEAR(norm(f_te), 10.0 * (1 - 1e-9), 1e-12);
  }
  {
    Vec3 f_te = (10.0 * (1 + 1e-9)) * kT1;
    const ContactForce f = bonded_contact(p, s, k, f_te);
    EXPECT_TRUE(f.broke);
  }
  // The tangential dashpot counts (total force, Eq. 10): spring 9.9 + c_t v_rt = 0.2 > 10 breaks.
  {
    ContactKinematics kv = k;
    kv.v_rel = (0.2 / p.ct) * kT1;
    Vec3 f_te = 9.9 * kT1;
    kv.dt = 0;  // no spring increment, only the dashpot
    const ContactForce f = bonded_contact(p, s, kv, f_te);
    EXPECT_TRUE(f.broke);
  }
}

// After a break the same step is evaluated as a frictional contact with delta_c_free (not
// delta_c): f_n = k_n delta_c_free - c_n v_rn, Coulomb-capped tangential force.
TEST(BondedContact, BrokenBondUsesFreeOverlap) {
  ContactParams p = params();
  BondStrength s;
  s.normal = 1.0;
  ContactKinematics k = static_kin(-4e-6, 2.5e-6);  // -f_n = 8 N > 1 N: tensile failure
  k.v_rel = -0.01 * kN;
  Vec3 f_te = 3.0 * kT1;
  const ContactForce f = bonded_contact(p, s, k, f_te);
  const double fn = p.kn * 2.5e-6 + p.cn * 0.01;
  EXPECT_TRUE(f.broke);
  EXPECT_TRUE(f.active);
  EXPECT_NEAR(f.fn, fn, kRel * fn);
  EXPECT_NEAR(f.fn_elastic, p.kn * 2.5e-6, kRel * p.kn * 2.5e-6);
  // The old 3 N spring exceeds mu f_n = 0.4 * 5.4 = 2.16 N: capped to the limit, sliding.
  EXPECT_TRUE(f.sliding);
  EXPECT_NEAR(norm(f_te), p.mu * fn, kRel * p.mu * fn);
  expect_vec_near(f.force_i, (p.mu * fn) * kT1 - fn * kN, 1e-12);
  // Identical to evaluating the frictional law directly with the free overlap.
  ContactKinematics kf = k;
  kf.delta_c = k.delta_c_free;
  Vec3 f_te2 = 3.0 * kT1;
  const ContactForce g = frictional_contact(p, kf, f_te2);
  expect_vec_near(f.force_i, g.force_i, 1e-12);
  expect_vec_near(f_te, f_te2, 1e-12);
}

// ---------------------------------------------------------------- Coulomb cap

// Sliding: |f_t| = mu max(f_n, 0) exactly, spring magnitude set to the limit along the trial
// spring direction, sliding flag set.
TEST(CoulombCap, SlidingCapsAtLimit) {
  const ContactParams p = params();
  ContactKinematics k = static_kin(1e-5, 1e-5);
  const Vec3 v_rt = 0.3 * kT1 - 0.1 * kT2;
  k.v_rel = v_rt;
  Vec3 f_te = 20.0 * kT1;  // far above mu k_n delta_c = 8 N
  const Vec3 trial = f_te + (p.kt * k.dt) * v_rt;
  const ContactForce f = frictional_contact(p, k, f_te);
  const double limit = p.mu * p.kn * k.delta_c;
  EXPECT_TRUE(f.sliding);
  const Vec3 ft = f.force_i + f.fn * kN;
  EXPECT_NEAR(norm(ft), limit, kRel * limit);
  EXPECT_NEAR(norm(f_te), limit, kRel * limit);
  expect_vec_near(f_te, (limit / norm(trial)) * trial, 1e-12);
}

// Below the limit the spring is the trial spring (old + k_t v_rt dt) and no sliding.
TEST(CoulombCap, BelowLimitSpringUnchanged) {
  const ContactParams p = params();
  ContactKinematics k = static_kin(1e-5, 1e-5);
  const Vec3 v_rt = 0.3 * kT1 - 0.1 * kT2;
  k.v_rel = v_rt;
  const Vec3 old = 5.0 * kT2;  // |trial + c_t v_rt| ~ 5 N < 8 N
  Vec3 f_te = old;
  const ContactForce f = frictional_contact(p, k, f_te);
  EXPECT_FALSE(f.sliding);
  expect_vec_near(f_te, old + (p.kt * k.dt) * v_rt, 1e-14);
  expect_vec_near(f.force_i + f.fn * kN, f_te + p.ct * v_rt, 1e-12);
  EXPECT_LE(norm(f.force_i + f.fn * kN), p.mu * f.fn);
}

// Net tensile normal force (separating dashpot beats the spring): limit mu max(f_n, 0) = 0, so
// the tangential force vanishes.
TEST(CoulombCap, TensileNetNormalForceGivesNoFriction) {
  const ContactParams p = params();
  ContactKinematics k = static_kin(1e-7, 1e-7);
  k.v_rel = 1.0 * kN + 0.1 * kT1;  // f_n = 0.2 - 40 < 0
  Vec3 f_te = 1.0 * kT1;
  const ContactForce f = frictional_contact(p, k, f_te);
  EXPECT_LT(f.fn, 0.0);
  EXPECT_TRUE(f.sliding);
  EXPECT_NEAR(norm(f.force_i + f.fn * kN), 0.0, 1e-15);
  EXPECT_EQ(f_te, Vec3{});
}

// ---------------------------------------------------------------- non-viscous damping (Eq. 6-7)

// -alpha |F| v/|v|: magnitude alpha |F|, direction opposite to v.
TEST(NonviscousDamping, MagnitudeAndDirection) {
  const Vec3 F{3.0, -4.0, 12.0};  // |F| = 13
  const Vec3 v{0.0, 2.0, -1.0};
  const Vec3 d = nonviscous_damping(0.7, F, v);
  EXPECT_NEAR(norm(d), 0.7 * 13.0, kRel * 9.1);
  expect_vec_near(d, (-0.7 * 13.0 / std::sqrt(5.0)) * v, 1e-12);
}

// Zero velocity or alpha = 0: no damping force.
TEST(NonviscousDamping, ZeroCases) {
  EXPECT_EQ(nonviscous_damping(0.7, {1, 2, 3}, {}), Vec3{});
  EXPECT_EQ(nonviscous_damping(0.0, {1, 2, 3}, {1, 0, 0}), Vec3{});
  EXPECT_EQ(nonviscous_damping(0.7, {}, {1, 0, 0}), Vec3{});
}

// ---------------------------------------------------------------- energy

// 0.5 k_n d^2 + 0.5 |f_te|^2 / k_t; with k_t = 0 only the normal part.
TEST(ContactElasticEnergy, ClosedForm) {
  ContactParams p;
  p.kn = 1e8;
  p.kt = 2e7;
  const Vec3 fte{3.0, 4.0, 0.0};
  const double e = 0.5 * 1e8 * 1e-10 + 0.5 * 25.0 / 2e7;
  EXPECT_NEAR(contact_elastic_energy(p, 1e-5, fte), e, kRel * e);
  p.kt = 0;
  EXPECT_NEAR(contact_elastic_energy(p, -1e-5, fte), 0.5 * 1e8 * 1e-10, kRel * 5e-3);
}

}  // namespace
}  // namespace ddem::law

namespace {

// Frozen topology (converged-scheme trials): a contact flagged as touching keeps its linear
// spring when the deformed overlap turns negative; unflagged, the same contact is open.
TEST(FrozenTopology, FrozenContactContinuesLinearly) {
  ddem::law::ContactParams p{1e6, 0.0, 0.0, 0.0, 0.5};
  ddem::law::ContactKinematics k;
  k.n = {0, 0, 1};
  k.delta_c = -2e-6;
  k.delta_c_free = -2e-6;
  k.dt = 1e-7;
  ddem::Vec3 spring;
  EXPECT_FALSE(ddem::law::frictional_contact(p, k, spring).active);
  k.frozen_in_contact = true;
  const auto f = ddem::law::frictional_contact(p, k, spring);
  EXPECT_TRUE(f.active);
  EXPECT_DOUBLE_EQ(f.fn, 1e6 * -2e-6);   // tension: k_n delta_c
  EXPECT_DOUBLE_EQ(f.force_i.z, -f.fn);  // on i: -f_n n, i.e. pulled towards j
}

}  // namespace
