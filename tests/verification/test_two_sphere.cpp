// Two-sphere problems with closed-form answers: the restitution coefficient of a linear
// spring-dashpot impact, and energy conservation of an undamped bonded pair.
#include <gtest/gtest.h>
#include <mpi.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

#include "ddem/solver/simulation.hpp"
#include "sim_probe.hpp"
#include "test_paths.hpp"

namespace {

using ddem::test::exact;

constexpr double kPi = 3.14159265358979323846;
constexpr double kRho = 1e-3, kDensity = 2500, kKn = 1e6;

double mass() { return kDensity * 4.0 / 3.0 * kPi * kRho * kRho * kRho; }

std::string pair_scenario(double spacing, bool bonded, double xi, double v0, double dt,
                          double end) {
  return "specimen:\n"
         "  lattice: {type: simple_cubic, counts: [2, 1, 1], radius: " +
         exact(kRho) + ", spacing: " + exact(spacing) +
         ", placement: origin}\n"
         "material:\n"
         "  density: " +
         exact(kDensity) +
         "\n"
         "  kn: " +
         exact(kKn) +
         "\n"
         "  xi_n: " +
         exact(xi) +
         "\n"
         "  bond: {enabled: " +
         (bonded ? "true" : "false") +
         "}\n"
         "sets: {left: {ids: [0]}, right: {ids: [1]}}\n"
         "initial_velocities:\n"
         "  - {set: left, velocity: [" +
         exact(v0) +
         ", 0, 0]}\n"
         "  - {set: right, velocity: [" +
         exact(-v0) +
         ", 0, 0]}\n"
         "time: {end: " +
         exact(end) + ", dt: " + exact(dt) + "}\n";
}

// Linear spring-dashpot normal impact: e = exp(-pi xi / sqrt(1 - xi^2)) for xi < 1, with the
// contact ending when the overlap returns to zero (Eq. 11, 15, 17, 19).
class Restitution : public ::testing::TestWithParam<double> {};

TEST_P(Restitution, MatchesClosedForm) {
  const double xi = GetParam();
  const double omega = std::sqrt(kKn / (0.5 * mass()));  // pair frequency, m_eff = m/2
  const double dt = 5e-4 / omega;
  const double gap = 2e-7, v0 = 0.1;
  const double contact_time = kPi / (omega * std::sqrt(1 - xi * xi));
  const double end = gap / (2 * v0) + 1.5 * contact_time;
  const ddem::Scenario sc = ddem::parse_scenario_text(
      pair_scenario(2 * kRho + gap, false, xi, v0, dt, end), "restitution.yaml");
  ddem::Simulation sim(MPI_COMM_WORLD, sc);
  while (sim.time() < end && !sim.unstable()) sim.step();
  ASSERT_FALSE(sim.unstable()) << sim.instability_message();
  const double v_before = 2 * v0;
  const double v_after = ddem::test::velocity_of(sim, 1).x - ddem::test::velocity_of(sim, 0).x;
  const double e = v_after / v_before;
  const double expected = std::exp(-kPi * xi / std::sqrt(1 - xi * xi));
  EXPECT_NEAR(e, expected, 1e-3) << "xi = " << xi;
  EXPECT_EQ(sim.diagnostics().contacts_active, 0) << "the spheres have separated";
}

INSTANTIATE_TEST_SUITE_P(DampingRatios, Restitution,
                         ::testing::Values(0.0, 0.1, 0.3, 0.5, 0.7, 0.9));

// An undamped bonded pair oscillates; velocity Verlet keeps the energy bounded with relative
// fluctuation ~ (omega dt)^2 / 4 and no drift. Checked over 1000 periods to 1e-6.
TEST(BondedPair, ConservesEnergyOver1000Periods) {
  const double omega = std::sqrt(kKn / (0.5 * mass()));
  const double dt = 1.5e-3 / omega;
  const double period = 2 * kPi / omega;
  const double v0 = 0.05;
  const ddem::Scenario sc = ddem::parse_scenario_text(
      pair_scenario(2 * kRho, true, 0.0, v0, dt, 1000 * period), "bonded_pair.yaml");
  ddem::Simulation sim(MPI_COMM_WORLD, sc);
  const ddem::Diagnostics d0 = sim.diagnostics();
  const double e0 = d0.kinetic + d0.elastic;
  ASSERT_NEAR(e0, mass() * v0 * v0, 1e-12 * e0);  // two particles at v0, unstretched
  double worst = 0;
  const auto steps = static_cast<long>(1000 * period / dt);
  for (long s = 1; s <= steps; ++s) {
    sim.step();
    if (s % 97 == 0 || s == steps) {
      const ddem::Diagnostics d = sim.diagnostics();
      worst = std::max(worst, std::abs(d.kinetic + d.elastic - e0) / e0);
    }
  }
  EXPECT_LT(worst, 1e-6);
  EXPECT_EQ(sim.diagnostics().bonds_intact, 1);
}

}  // namespace
