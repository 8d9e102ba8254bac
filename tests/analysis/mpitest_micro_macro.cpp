// Micro-macro quantities of a distributed assembly (paper Section 4): Bagi's strain (Eq. 43)
// from the hull surface equals the serial cell sum and is bit for bit independent of the
// decomposition, and the averaged stress (Eq. 42, and the particle-stress form) of a bonded
// lattice in static equilibrium under point loads equals F / A.
#include <gtest/gtest.h>
#include <mpi.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include "ddem/analysis/bagi_strain.hpp"
#include "ddem/analysis/micro_macro.hpp"
#include "ddem/io/scenario.hpp"
#include "ddem/solver/simulation.hpp"
#include "mpi_support.hpp"
#include "test_paths.hpp"

namespace {

using ddem::Mat3;
using ddem::Sym3;
using ddem::Vec3;
using ddem::test::exact;
using ddem::test::rank_of;
using ddem::test::size_of;

bool same_bits(const Mat3& a, const Mat3& b) {
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      if (!(a(i, j) == b(i, j))) return false;
  return true;
}

// Reference points: a jittered 6 x 5 x 7 lattice (deterministic), and a smooth non-affine
// displacement field of them.
std::vector<Vec3> reference_points() {
  std::vector<Vec3> p;
  std::uint64_t s = 12345;
  auto rnd = [&] {
    s = s * 6364136223846793005ULL + 1442695040888963407ULL;
    return static_cast<double>(s >> 11) * 0x1.0p-53 - 0.5;
  };
  for (int i = 0; i < 6; ++i)
    for (int j = 0; j < 5; ++j)
      for (int k = 0; k < 7; ++k)
        p.push_back({2e-3 * (i + 0.2 * rnd()), 2e-3 * (j + 0.2 * rnd()), 2e-3 * (k + 0.2 * rnd())});
  return p;
}

Vec3 displacement(const Vec3& x) {
  return {1e-4 * x.x - 3e-4 * x.z + 2e-3 * x.y * x.y,
          -2e-4 * x.y + 0.05 * std::sin(300 * x.z) * x.x, -8e-4 * x.z + 1e-4 * x.x};
}

// This rank's share of the points: gids r, r + size, ... stored in descending order, so that
// neither the rank's slice nor its order match the gid order.
ddem::ParticleStore distributed(const std::vector<Vec3>& x0, MPI_Comm comm) {
  ddem::ParticleStore p;
  const int r = rank_of(comm), n = size_of(comm);
  for (std::int64_t g = static_cast<std::int64_t>(x0.size()) - 1; g >= 0; --g)
    if (g % n == r) {
      const std::size_t k = p.push_back(g, x0[g], 1e-3, 2500);
      p.x[k] = x0[g] + displacement(x0[g]);
    }
  p.n_owned = p.size();
  return p;
}

double max_abs(const Mat3& g) {
  double m = 0;
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 3; ++b) m = std::max(m, std::abs(g(a, b)));
  return m;
}

TEST(ParallelBagiStrain, EqualsTheSerialCellSumAndIsTheSameBitsOnAnyRanks) {
  const std::vector<Vec3> x0 = reference_points();
  std::vector<Vec3> u(x0.size());
  // Exactly the displacements the parallel class sees: (x0 + u) - x0.
  for (std::size_t i = 0; i < x0.size(); ++i) u[i] = (x0[i] + displacement(x0[i])) - x0[i];
  const ddem::BagiStrain serial(x0);
  const Mat3 expected = serial.displacement_gradient(u);

  // Every rank alone (all points on one rank) gives the reference bits of the parallel class.
  const ddem::ParticleStore all = distributed(x0, MPI_COMM_SELF);
  const ddem::ParallelBagiStrain alone(MPI_COMM_SELF, all);
  const Mat3 one_rank = alone.displacement_gradient(all);
  // The surface sum equals the cell sum over the whole tiling up to round-off (the points are
  // in general position, so both tile the same hull surface).
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 3; ++b)
      EXPECT_NEAR(one_rank(a, b), expected(a, b), 1e-12 * max_abs(expected)) << a << b;
  EXPECT_NEAR(alone.stats().volume, serial.volume(), 1e-13 * serial.volume());
  EXPECT_GT(std::abs(expected(2, 2)), 1e-4);  // a real deformation, not a trivial zero

  // On the world and on sub-communicators (even / odd ranks): the class uses the one it gets,
  // and the bits do not depend on how the particles are spread.
  MPI_Comm half;
  MPI_Comm_split(MPI_COMM_WORLD, rank_of(MPI_COMM_WORLD) % 2, 0, &half);
  for (MPI_Comm comm : {MPI_COMM_WORLD, half}) {
    const ddem::ParticleStore p = distributed(x0, comm);
    const ddem::ParallelBagiStrain bagi(comm, p);
    EXPECT_TRUE(same_bits(bagi.displacement_gradient(p), one_rank)) << "on " << size_of(comm);
    EXPECT_EQ(bagi.stats().n_points, static_cast<std::int64_t>(x0.size()));
    EXPECT_EQ(bagi.stats().n_surface_points, alone.stats().n_surface_points);
    EXPECT_EQ(bagi.stats().volume, alone.stats().volume);
    EXPECT_EQ(bagi.strain(p), ddem::symmetric_part(one_rank));
  }
  MPI_Comm_free(&half);
}

// Only points of the outer layer of the 6 x 5 x 7 lattice can be on the hull surface: the
// table holds no interior point, and far fewer points than the specimen.
TEST(ParallelBagiStrain, KeepsOnlyTheSurfacePoints) {
  const std::vector<Vec3> x0 = reference_points();
  const ddem::ParticleStore p = distributed(x0, MPI_COMM_WORLD);
  const ddem::ParallelBagiStrain bagi(MPI_COMM_WORLD, p);
  const auto& gids = bagi.surface_gids();
  ASSERT_GE(gids.size(), 8u);
  EXPECT_EQ(bagi.stats().n_surface_points, static_cast<std::int64_t>(gids.size()));
  for (std::int64_t g : gids) {  // gid = (i * 5 + j) * 7 + k
    const int i = static_cast<int>(g / 35), j = static_cast<int>(g / 7 % 5),
              k = static_cast<int>(g % 7);
    EXPECT_TRUE(i == 0 || i == 5 || j == 0 || j == 4 || k == 0 || k == 6) << "gid " << g;
  }
  EXPECT_LE(gids.size(), 210u - 60u);
  EXPECT_LE(bagi.stats().n_candidates, 210);
}

// An exact lattice: its faces are planes full of coplanar points, the hard case for the hull
// filter. Every one of the 5 x 4 x 6 - 3 x 2 x 4 = 96 boundary points must be found on any
// decomposition, an affine field is reproduced, a field on interior points only averages to
// exactly zero, and a non-affine field gives the same bits on any ranks.
TEST(ParallelBagiStrain, ExactLatticeFindsEveryFacePoint) {
  std::vector<Vec3> x0;
  for (int i = 0; i < 5; ++i)
    for (int j = 0; j < 4; ++j)
      for (int k = 0; k < 6; ++k) x0.push_back({2e-3 * i, 2e-3 * j, 2e-3 * k});
  auto evaluate = [&](MPI_Comm comm, auto field, std::int64_t* n_surface) {
    ddem::ParticleStore p = distributed(x0, comm);
    for (std::size_t i = 0; i < p.n_owned; ++i) p.x[i] = p.x0[i] + field(p.gid[i], p.x0[i]);
    const ddem::ParallelBagiStrain bagi(comm, p);
    *n_surface = bagi.stats().n_surface_points;
    EXPECT_NEAR(bagi.stats().volume, 8e-3 * 6e-3 * 10e-3, 1e-15);
    return bagi.displacement_gradient(p);
  };
  std::int64_t n_world = 0, n_self = 0;
  auto affine = [](std::int64_t, const Vec3& x) {
    return Vec3{1e-3 * x.x + 2e-4 * x.z, -5e-4 * x.y, 3e-4 * x.x - 2e-3 * x.z};
  };
  const Mat3 g = evaluate(MPI_COMM_WORLD, affine, &n_world);
  EXPECT_EQ(n_world, 96);
  EXPECT_NEAR(g(0, 0), 1e-3, 1e-15);
  EXPECT_NEAR(g(0, 2), 2e-4, 1e-15);
  EXPECT_NEAR(g(1, 1), -5e-4, 1e-15);
  EXPECT_NEAR(g(2, 0), 3e-4, 1e-15);
  EXPECT_NEAR(g(2, 2), -2e-3, 1e-15);
  EXPECT_NEAR(g(0, 1), 0.0, 1e-15);
  auto interior_only = [](std::int64_t gid, const Vec3&) {
    const int i = static_cast<int>(gid / 24), j = static_cast<int>(gid / 6 % 4),
              k = static_cast<int>(gid % 6);
    const bool inside = i > 0 && i < 4 && j > 0 && j < 3 && k > 0 && k < 5;
    return inside ? Vec3{1e-5, -2e-5, 3e-5} : Vec3{0, 0, 0};
  };
  EXPECT_EQ(max_abs(evaluate(MPI_COMM_WORLD, interior_only, &n_world)), 0.0);
  auto wavy = [](std::int64_t, const Vec3& x) { return displacement(x); };
  const Mat3 world = evaluate(MPI_COMM_WORLD, wavy, &n_world);
  const Mat3 self = evaluate(MPI_COMM_SELF, wavy, &n_self);
  EXPECT_TRUE(same_bits(world, self));
  EXPECT_EQ(n_world, n_self);
  EXPECT_GT(std::abs(world(2, 2)), 1e-4);
}

TEST(ParallelBagiStrain, AffineFieldExactAndMismatchedIdsRejected) {
  const std::vector<Vec3> x0 = reference_points();
  ddem::ParticleStore p = distributed(x0, MPI_COMM_WORLD);
  const ddem::ParallelBagiStrain bagi(MPI_COMM_WORLD, p);
  const Mat3 h = [] {
    Mat3 m;
    m(0, 0) = 1e-3, m(0, 1) = -2e-4, m(1, 1) = 5e-4, m(2, 0) = 3e-4, m(2, 2) = -2e-3;
    return m;
  }();
  for (std::size_t i = 0; i < p.n_owned; ++i) {
    const Vec3& x = p.x0[i];
    p.x[i] = x + Vec3{h(0, 0) * x.x + h(0, 1) * x.y, h(1, 1) * x.y, h(2, 0) * x.x + h(2, 2) * x.z};
  }
  const Mat3 g = bagi.displacement_gradient(p);
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 3; ++b) EXPECT_NEAR(g(a, b), h(a, b), 1e-12 * 2e-3) << a << b;
  // A particle missing (rank 0 drops its first one): every rank throws.
  if (rank_of(MPI_COMM_WORLD) == 0) p.resize(p.n_owned - 1), p.n_owned -= 1;
  EXPECT_THROW(bagi.displacement_gradient(p), std::runtime_error);
}

// ---- with the solver ----

// A bonded, jittered, polydisperse lattice loaded on its top layer (deformable particles).
const char* kJittered = R"(
specimen:
  lattice: {type: simple_cubic, counts: [4, 4, 6], radius: 1.0e-3,
            jitter: 0.03, radius_variation: 0.05, seed: 3}
material: {density: 2500, kn: 1.0e6, kt_over_kn: 0.3, xi_n: 0.7, xi_t: 0.7,
           deformable: true, E_p: 5.0e9, nu_p: 0.3, bond: {gap_tolerance: 0.35}}
damping: {alpha_t: 0.1, alpha_r: 0.1}
sets:
  top: {layer: {axis: z, side: max}}
  bottom: {layer: {axis: z, side: min}}
constraints: [{set: bottom, fix: [x, y, z]}]
loads: [{set: top, direction: [0.2, 0, -1], curve: [[0, 0], [1.0e-3, 1.0]]}]
time: {end: 1.0e-3}
)";

TEST(SimulationMicroMacro, BagiStrainAndStressDoNotDependOnTheRankCount) {
  const ddem::Scenario sc = ddem::parse_scenario_text(kJittered, "jittered.yaml");
  auto run = [&](MPI_Comm comm, Sym3& strain, ddem::micro::AverageStress& stress) {
    ddem::Simulation sim(comm, sc);
    const ddem::ParallelBagiStrain bagi(comm, sim.particles());
    for (int s = 0; s < 400; ++s) sim.step();
    ASSERT_FALSE(sim.unstable());
    strain = bagi.strain(sim.particles());
    stress = sim.average_stress(1e-6);
  };
  Sym3 e_all, e_one;
  ddem::micro::AverageStress s_all, s_one;
  run(MPI_COMM_WORLD, e_all, s_all);
  if (rank_of(MPI_COMM_WORLD) != 0) return;
  run(MPI_COMM_SELF, e_one, s_one);
  EXPECT_EQ(e_all, e_one) << "Bagi strain differs between " << size_of(MPI_COMM_WORLD)
                          << " ranks and 1";
  EXPECT_LT(e_all.zz, -1e-6);  // compressed
  // Stress sums are reduced in a rank-dependent order: equal up to round-off.
  const double scale = std::abs(s_one.contacts.zz);
  EXPECT_GT(scale, 0.0);
  EXPECT_LE(ddem::frobenius(Sym3{s_all.contacts} + (-1.0) * s_one.contacts), 1e-12 * scale);
  EXPECT_LE(ddem::frobenius(Sym3{s_all.particles} + (-1.0) * s_one.particles), 1e-12 * scale);
}

// Simple cubic 3 x 3 x 4 of touching spheres (rho = 1 mm), bonded; F per top particle along -z
// at the centre, ramped then held; bottom layer fixed in z, mid planes in x and y. Viscous
// contact damping only: with the non-viscous damping of Eq. 6-7 (alpha_t = alpha_r = 0.1) the
// deformable lattice keeps a period-2 chatter (xx and yy swap every step, about 1e-4 of
// sigma_zz) instead of coming to rest, because -alpha |F| v/|v| is discontinuous at v = 0.
constexpr int kSide = 3, kLayers = 4;
constexpr double kRho = 1e-3, kForce = 1.0;

std::string point_load_scenario(bool deformable, bool bottom_wall = false) {
  return "specimen:\n  lattice: {type: simple_cubic, counts: [" + std::to_string(kSide) + ", " +
         std::to_string(kSide) + ", " + std::to_string(kLayers) + "], radius: " + exact(kRho) +
         "}\n"
         "material: {density: 2500, kn: 1.0e6, kt_over_kn: 0.2, xi_n: 0.7, xi_t: 0.7, "
         "deformable: " +
         (deformable ? "true" : "false") + ", E_p: 5.0e9, nu_p: 0.25}\n" +
         "sets:\n"
         "  top: {layer: {axis: z, side: max}}\n"
         "  bottom: {layer: {axis: z, side: min}}\n"
         "  mid_x: {plane: {axis: x, value: 0.0}}\n"
         "  mid_y: {plane: {axis: y, value: 0.0}}\n"
         "constraints:\n" +
         std::string(bottom_wall ? "" : "  - {set: bottom, fix: [z]}\n") +
         "  - {set: mid_x, fix: [x]}\n"
         "  - {set: mid_y, fix: [y]}\n"
         "loads: [{set: top, direction: [0, 0, -1], curve: [[0, 0], [1.0e-3, " +
         exact(kForce) + "]]}]\n" + "time: {end: 6.0e-3}\n" +
         (bottom_wall ? "walls: [{point: [0, 0, " + exact(-kRho) +
                            "], normal: [0, 0, 1], kn: 1.0e7, xi_n: 0.7}]\n"
                      : std::string());
}

// Mean z of the top and bottom layers (current positions), on every rank.
double centre_height(const ddem::Simulation& sim) {
  const ddem::ParticleStore& p = sim.particles();
  double s[2] = {0, 0}, g[2];
  for (std::size_t i = 0; i < p.n_owned; ++i) {
    if (p.x0[i].z > (kLayers - 1.5) * 2 * kRho) s[0] += p.x[i].z;
    if (p.x0[i].z < 0.5 * kRho) s[1] += p.x[i].z;
  }
  MPI_Allreduce(s, g, 2, MPI_DOUBLE, MPI_SUM, sim.comm());
  return (g[0] - g[1]) / (kSide * kSide);
}

// sum over the particle-particle contacts of (rho_a + rho_b - d) sym(n (x) f): what the
// particle-stress form adds to Eq. 42 (no walls here). On every rank.
Sym3 arm_correction(const ddem::Simulation& sim) {
  const ddem::ParticleStore& p = sim.particles();
  const ddem::ContactStore& c = sim.contacts();
  const ddem::PairResults& r = sim.pair_results();  // kept: keep_pair_results(true)
  Sym3 s;
  for (std::size_t k = 0; k < c.size(); ++k) {
    if (c.a[k] >= p.n_owned || !r.active[k]) continue;
    const Vec3 l = p.x[c.b[k]] - p.x[c.a[k]];
    const double d = norm(l);
    s += ((p.radius[c.a[k]] + p.radius[c.b[k]] - d) / d) * ddem::sym_outer(l, r.force[k]);
  }
  double v[6] = {s.xx, s.yy, s.zz, s.xy, s.yz, s.xz}, g[6];
  MPI_Allreduce(v, g, 6, MPI_DOUBLE, MPI_SUM, sim.comm());
  return {g[0], g[1], g[2], g[3], g[4], g[5]};
}

class PointLoads : public ::testing::TestWithParam<bool> {};

// In static equilibrium sum_c L^c (x) f^c = sum_p x_p (x) F_ext,p (the external forces act at
// the centres), so Eq. 42 over V = A * (centre height) gives sigma_zz = -F_total / A exactly.
TEST_P(PointLoads, AveragedStressEqualsForceOverArea) {
  const ddem::Scenario sc = ddem::parse_scenario_text(point_load_scenario(GetParam()), "pl.yaml");
  ddem::Simulation sim(MPI_COMM_WORLD, sc);
  sim.keep_pair_results(true);  // for the arm correction below
  while (sim.time() < sc.time.end && !sim.unstable()) sim.step();
  ASSERT_FALSE(sim.unstable());
  const double area = (kSide * 2 * kRho) * (kSide * 2 * kRho);
  const double f_total = kSide * kSide * kForce;
  const double hc = centre_height(sim);
  const double volume = area * hc;
  const ddem::micro::AverageStress s = sim.average_stress(volume);
  const double expected = -f_total / area;  // compression negative
  // At rest to round-off after the hold (measured: 1e-15 rigid, 1e-14 deformable).
  EXPECT_NEAR(s.contacts.zz, expected, 1e-9 * std::abs(expected));
  for (double other : {s.contacts.xx, s.contacts.yy, s.contacts.xy, s.contacts.yz, s.contacts.xz})
    EXPECT_LE(std::abs(other), 1e-9 * std::abs(expected));

  // The particle-stress form (arms rho n) differs from Eq. 42 (L = d n) by the overlaps only.
  const Sym3 corr = (1.0 / volume) * arm_correction(sim);
  const Sym3 diff = Sym3{s.particles} + (-1.0) * s.contacts;
  EXPECT_LE(ddem::frobenius(diff + (-1.0) * corr), 1e-9 * std::abs(expected));
  const double rel = (s.particles.zz - s.contacts.zz) / std::abs(expected);
  // About the overlap over the distance, k_n delta = F: F / (k_n 2 rho) = 5e-4 per contact.
  EXPECT_GT(std::abs(rel), 1e-4);
  EXPECT_LT(std::abs(rel), 2e-3);
  if (rank_of(MPI_COMM_WORLD) == 0)
    std::printf(
        "[ measured ] %s: Eq.42 sigma_zz / (-F/A) - 1 = %.3e, particle form / (-F/A) - 1 "
        "= %.3e\n",
        GetParam() ? "deformable" : "rigid", s.contacts.zz / expected - 1,
        s.particles.zz / expected - 1);
}

// The same lattice resting on a rigid plate instead of fixed bottom centres. Eq. 42 has no term
// for the plate contacts and still gives -F/A over V = A * (centre height): the plate's
// reactions act on the bottom particles, whose centres are the lower end of the branch-vector
// sum. The particle-stress form includes the plate contacts with their arms rho, so it sees
// the height H_c + rho: with V = A H_c it is larger by rho / H_c (1/6 here); over a specimen
// between two plates it is the full height H_c + 2 rho that makes it F/A.
TEST(PlateContacts, ParticleFormIncludesThePlateArms) {
  const ddem::Scenario sc =
      ddem::parse_scenario_text(point_load_scenario(false, true), "plate.yaml");
  ddem::Simulation sim(MPI_COMM_WORLD, sc);
  while (sim.time() < sc.time.end && !sim.unstable()) sim.step();
  ASSERT_FALSE(sim.unstable());
  const double area = (kSide * 2 * kRho) * (kSide * 2 * kRho);
  const double expected = -kSide * kSide * kForce / area;
  const double hc = centre_height(sim);
  const ddem::micro::AverageStress s = sim.average_stress(area * hc);
  ASSERT_EQ(sim.diagnostics().wall_force.size(), 1u);
  EXPECT_NEAR(s.contacts.zz, expected, 1e-9 * std::abs(expected));
  EXPECT_NEAR(s.particles.zz / s.contacts.zz - 1, kRho / hc, 2e-3);
  // Over the height including the plate arm, the particle form is F/A up to the overlaps.
  const ddem::micro::AverageStress t = sim.average_stress(area * (hc + kRho));
  EXPECT_NEAR(t.particles.zz, expected, 2e-3 * std::abs(expected));
  if (rank_of(MPI_COMM_WORLD) == 0)
    std::printf(
        "[ measured ] plate: Eq.42 / (-F/A) - 1 = %.3e over A H_c; particle form / "
        "(-F/A) - 1 = %.3e over A H_c, %.3e over A (H_c + rho)\n",
        s.contacts.zz / expected - 1, s.particles.zz / expected - 1, t.particles.zz / expected - 1);
}

INSTANTIATE_TEST_SUITE_P(RigidAndDeformable, PointLoads, ::testing::Values(false, true),
                         [](const auto& info) { return info.param ? "deformable" : "rigid"; });

}  // namespace
