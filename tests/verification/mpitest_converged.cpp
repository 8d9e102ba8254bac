// The converged scheme (Eq. 32 solved every step with PETSc SNES) against the lagged one (Eq. 37)
// and the closed form of Appendix A, on a 5 x 5 x 10 simple-cubic column with the Section 5.1
// material and loading. With c = 3 k_n / (pi E_p rho), the lagged scheme diverges once
// c (1 + nu_p) >= 1 (Eq. B16, docs/physics.md); the converged one does not.
#include <gtest/gtest.h>
#include <mpi.h>

#include <cmath>
#include <string>
#include <vector>

#include "ddem/io/scenario.hpp"
#include "ddem/run/runner.hpp"
#include "ddem/solver/simulation.hpp"
#include "test_paths.hpp"

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kKn = 1e8, kRho = 1e-3, kNu = 0.33, kF = 1e4;
constexpr int kLayers = 10;

double young_for(double c_times_1_plus_nu) {
  return 3 * kKn * (1 + kNu) / (kPi * kRho * c_times_1_plus_nu);
}

// Appendix A (A13, corrected A18, A20) for n_l layers.
double shortening_closed_form(double E, double F = kF) {
  const double k1 = kPi * E * kRho * kKn / (3 * kKn + kPi * E * kRho);
  const double k2 = 4 * kPi * E * kRho * kKn / (9 * kKn + 4 * kPi * E * kRho);
  return (kLayers - 3) * F / k1 + 2 * F / k2;
}
// A22-A24 for a 5-wide specimen: the side particle sits 2 particles from the fixed mid plane,
// so u_x = 4 Delta u_x.
double lateral_closed_form(double E, double F = kF) {
  return 4 * kRho * kNu * 3 * F / (2 * kPi * E * kRho * kRho);
}

ddem::RunResult run(const std::string& scheme, double E, const std::string& name,
                    std::vector<std::string> extra = {}) {
  const std::string out = ddem::test::scratch_dir("converged_" + name);
  std::vector<std::string> overrides = {
      "scheme=" + scheme,
      "material.E_p=" + ddem::test::exact(E),
      "specimen.lattice.counts=[5, 5, " + std::to_string(kLayers) + "]",
      "monitor.probe.position=[4.0e-3, 0, 8.0e-3]",
      "output.directory=" + out,
      "output.snapshot_every=1000000"};
  overrides.insert(overrides.end(), extra.begin(), extra.end());
  const ddem::Scenario sc = ddem::parse_scenario(
      ddem::test::source_path("examples/simple_cubic/deformable_E2.0e11.yaml"), overrides);
  return ddem::run_scenario(MPI_COMM_WORLD, sc, true);
}

void expect_appendix_a(const ddem::RunResult& r, double E) {
  ASSERT_EQ(r.exit_code, 0);
  const double dh = shortening_closed_form(E), ux = lateral_closed_form(E);
  EXPECT_NEAR(r.final_state.shortening, dh, 0.01 * dh);
  EXPECT_NEAR(r.final_state.probe_u.x, ux, 0.03 * ux);
}

TEST(ConvergedScheme, StableJustBeyondTheLaggedLimit) {
  const double E = young_for(1.1);
  const ddem::RunResult converged = run("converged", E, "1.1");
  expect_appendix_a(converged, E);
  EXPECT_GE(converged.final_state.solver_iterations, 1) << "the solve did iterate";
  EXPECT_LT(converged.final_state.solver_residual, 1e-12);
  // The lagged scheme at the same E_p stops as unstable.
  EXPECT_EQ(run("lagged", E, "lagged_1.1").exit_code, 3);
}

TEST(ConvergedScheme, StableFarBeyondTheLaggedLimit) {
  const double E = young_for(3.0);
  expect_appendix_a(run("converged", E, "3"), E);
}

// Ten times the lagged limit (rho(B) about 10): the assembled Newton solve still converges every
// step and the answer stays within 1% of Appendix A, shortening and lateral displacement. The
// load is a tenth of Section 5.1's: at the full load these particles, ten times softer than at
// the limit, would shorten the column by 40%, far outside the linear closed form (and the run
// turns dynamically unstable near the end of the ramp with either Jacobian).
TEST(ConvergedScheme, StableAtTenTimesTheLaggedLimit) {
  const double E = young_for(10.0), F = 0.1 * kF;
  const ddem::RunResult r =
      run("converged", E, "10",
          {"loads=[{set: top, direction: [0, 0, -1], curve: [[0, 0], [1.0e-3, " +
           ddem::test::exact(F) + "], [1.2e-3, " + ddem::test::exact(F) + "]]}]"});
  ASSERT_EQ(r.exit_code, 0);
  const double dh = shortening_closed_form(E, F), ux = lateral_closed_form(E, F);
  EXPECT_NEAR(r.final_state.shortening, dh, 0.01 * dh);
  EXPECT_NEAR(r.final_state.probe_u.x, ux, 0.01 * ux);
  EXPECT_LT(r.final_state.solver_residual, 1e-12);
}

TEST(ConvergedScheme, LaggedStableBelowTheLimit) {
  const double E = young_for(0.9);
  expect_appendix_a(run("lagged", E, "lagged_0.9"), E);
}

TEST(ConvergedScheme, AgreesWithLaggedWhereBothAreStable) {
  const ddem::RunResult lagged = run("lagged", 2.0e11, "lagged_2e11");
  const ddem::RunResult converged = run("converged", 2.0e11, "converged_2e11");
  ASSERT_EQ(lagged.exit_code, 0);
  ASSERT_EQ(converged.exit_code, 0);
  EXPECT_NEAR(converged.final_state.shortening, lagged.final_state.shortening,
              0.005 * lagged.final_state.shortening);
  EXPECT_NEAR(converged.final_state.probe_u.x, lagged.final_state.probe_u.x,
              0.005 * lagged.final_state.probe_u.x);
}

}  // namespace

namespace {

// The converged scheme's answer depends on the rank count only through the Krylov solver's
// reductions: within the solver tolerance of a one-rank run.
TEST(ConvergedScheme, SameResultOnAnyRankCountWithinSolverTolerance) {
  const ddem::Scenario sc =
      ddem::parse_scenario(ddem::test::source_path("examples/simple_cubic/deformable_E2.0e11.yaml"),
                           {"scheme=converged", "material.E_p=" + ddem::test::exact(young_for(2.0)),
                            "specimen.lattice.counts=[5, 5, 10]", "time.end=2.0e-4",
                            "monitor.probe.position=[4.0e-3, 0, 8.0e-3]"});
  auto run_on = [&](MPI_Comm comm) {
    ddem::Simulation sim(comm, sc);
    while (sim.time() < sc.time.end && !sim.unstable()) sim.step();
    EXPECT_FALSE(sim.unstable()) << sim.instability_message();
    return sim.diagnostics();
  };
  const ddem::Diagnostics many = run_on(MPI_COMM_WORLD);
  int rank = 0;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  if (rank != 0) return;
  const ddem::Diagnostics one = run_on(MPI_COMM_SELF);
  EXPECT_GT(one.shortening, 0.0);
  EXPECT_NEAR(many.shortening, one.shortening, 1e-8 * one.shortening);
  EXPECT_NEAR(many.probe_u.x, one.probe_u.x, 1e-8 * std::abs(one.probe_u.x));
}

}  // namespace
