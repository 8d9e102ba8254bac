// Verification against the closed-form solution of the paper's Section 5.1 / Appendix A:
// uniaxial compression of a 9 x 9 x 20 simple-cubic cuboid of bonded spheres, rigid and
// deformable. Runs the shipped example scenarios end to end at 1, 2 and 4 ranks.
#include <gtest/gtest.h>
#include <mpi.h>

#include <cmath>
#include <string>

#include "ddem/io/scenario.hpp"
#include "ddem/run/runner.hpp"
#include "test_paths.hpp"

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kF = 1.0e4;     // N per top-layer particle (Section 5.1)
constexpr double kKn = 1.0e8;    // N/m
constexpr double kRho = 1.0e-3;  // m
constexpr double kNu = 0.33;
constexpr int kLayers = 20;

// Appendix A with the erratum of docs/physics.md for Eq. A18:
//   k' = pi E rho kn / (3 kn + pi E rho)             (A13), internal pairs
//   k'' = 4 pi E rho kn / (9 kn + 4 pi E rho)        (A18 corrected), pairs with an end particle
//   Delta H = (n_l - 3) F / k' + 2 F / k''           (A20)
//   u_x = 8 rho nu 3 F / (2 pi E rho^2)              (A22-A24)
double shortening_closed_form(double E) {
  if (E == 0) return (kLayers - 1) * kF / kKn;  // rigid: n_l - 1 springs in series
  const double k1 = kPi * E * kRho * kKn / (3 * kKn + kPi * E * kRho);
  const double k2 = 4 * kPi * E * kRho * kKn / (9 * kKn + 4 * kPi * E * kRho);
  return (kLayers - 3) * kF / k1 + 2 * kF / k2;
}
double lateral_closed_form(double E) {
  return 8 * kRho * kNu * 3 * kF / (2 * kPi * E * kRho * kRho);
}

struct Case {
  const char* file;
  double E;          // 0 for rigid
  const char* name;  // test and scratch directory name
};

class SimpleCubic : public ::testing::TestWithParam<Case> {};

TEST_P(SimpleCubic, MatchesAppendixA) {
  const Case c = GetParam();
  const std::string out = ddem::test::scratch_dir(std::string("simple_cubic_") + c.name);
  const ddem::Scenario sc = ddem::parse_scenario(
      ddem::test::source_path(c.file), {"output.directory=" + out, "output.snapshot_every=100000"});
  const ddem::RunResult r = ddem::run_scenario(MPI_COMM_WORLD, sc, /*quiet=*/true);
  ASSERT_EQ(r.exit_code, 0);

  // Closed-form values agree with the paper's Table 1 (a check of the formulas themselves).
  if (c.E == 1.5e11) {
    EXPECT_NEAR(shortening_closed_form(c.E), 3.078e-3, 0.5e-5);
  }
  if (c.E == 2.0e11) {
    EXPECT_NEAR(lateral_closed_form(c.E), 6.30e-5, 0.01e-5);
  }

  const double dh = shortening_closed_form(c.E);
  EXPECT_NEAR(r.final_state.shortening, dh, 0.01 * dh) << "final shortening within 1%";
  if (c.E == 0) {
    EXPECT_LT(std::abs(r.final_state.probe_u.x), 1e-9) << "rigid particles: no lateral motion";
  } else {
    const double ux = lateral_closed_form(c.E);
    EXPECT_NEAR(r.final_state.probe_u.x, ux, 0.03 * ux)
        << "lateral mid-side displacement within 3%";
  }
  // Quasi-static: kinetic/elastic below 0.05 over the second half of the loading (Section 5.1).
  EXPECT_GT(r.max_energy_ratio_second_half_load, 0.0);
  EXPECT_LT(r.max_energy_ratio_second_half_load, 0.05);
  EXPECT_EQ(r.final_state.bonds_broken, 0);
  EXPECT_EQ(r.final_state.bonds_intact, 4419);  // 2 * 8*9*20 + 9*9*19 bonds
}

INSTANTIATE_TEST_SUITE_P(
    Section5_1, SimpleCubic,
    ::testing::Values(Case{"examples/simple_cubic/rigid.yaml", 0.0, "rigid"},
                      Case{"examples/simple_cubic/deformable_E1.5e11.yaml", 1.5e11, "E150GPa"},
                      Case{"examples/simple_cubic/deformable_E2.0e11.yaml", 2.0e11, "E200GPa"},
                      Case{"examples/simple_cubic/deformable_E2.5e11.yaml", 2.5e11, "E250GPa"}),
    [](const auto& info) { return std::string(info.param.name); });

}  // namespace
