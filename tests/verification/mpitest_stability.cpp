// Convergence of the lagged scheme (paper Section 3.7, Appendix B): the matrix-free estimate of
// the iteration matrix's spectral radius against Eq. B15 on the simple-cubic specimen, and the
// relaxed lagged scheme with the proposed factor running stably far beyond Eq. B16.
#include <gtest/gtest.h>
#include <mpi.h>

#include <algorithm>
#include <cmath>
#include <string>

#include "ddem/run/runner.hpp"
#include "ddem/solver/simulation.hpp"
#include "test_paths.hpp"

namespace {

using ddem::test::exact;
constexpr double kPi = 3.14159265358979323846;
constexpr double kKn = 1e8, kRho = 1e-3, kF = 1e4;

std::string example() {
  return ddem::test::source_path("examples/simple_cubic/deformable_E2.0e11.yaml");
}

// Eq. B15: rho(B) = 3 k_n (1 + nu_p) / (pi E_p rho) for the infinite simple-cubic lattice.
double b15(double E, double nu) { return 3 * kKn * (1 + nu) / (kPi * E * kRho); }

double spectral_radius(double E, double nu, const std::string& counts = "[9, 9, 20]") {
  const ddem::Scenario sc =
      ddem::parse_scenario(example(), {"material.E_p=" + exact(E), "material.nu_p=" + exact(nu),
                                       "specimen.lattice.counts=" + counts});
  ddem::Simulation sim(MPI_COMM_WORLD, sc);
  const auto spec = sim.lagged_spectrum();
  EXPECT_TRUE(spec.converged);
  EXPECT_LT(spec.dominant, 0.0) << "the iteration matrix's eigenvalues are negative (Appendix B)";
  return std::abs(spec.dominant);
}

struct Case {
  double E, nu;
};
class SpectralRadius : public ::testing::TestWithParam<Case> {};

// The finite 9 x 9 x 20 specimen has a few per cent fewer contacts per particle than the
// infinite lattice of Appendix B, hence a slightly smaller radius: within 3% of Eq. B15.
TEST_P(SpectralRadius, MatchesEqB15OnTheSimpleCubicSpecimen) {
  const auto [E, nu] = GetParam();
  const double rho = spectral_radius(E, nu);
  EXPECT_NEAR(rho, b15(E, nu), 0.03 * b15(E, nu)) << "E_p = " << E << ", nu_p = " << nu;
  EXPECT_LE(rho, b15(E, nu) * (1 + 1e-6)) << "a finite specimen cannot exceed the lattice value";
}

INSTANTIATE_TEST_SUITE_P(Section5_1, SpectralRadius,
                         ::testing::Values(Case{2.0e11, 0.33}, Case{1.0e11, 0.05},
                                           Case{3.0e11, 0.45}, Case{1.155e11, 0.2}));

// D scales with 1 / E_p, so the spectral radius does too: the basis of the stable E_p range.
TEST(SpectralRadius, InverselyProportionalToParticleModulus) {
  const double a = spectral_radius(2.0e11, 0.3, "[5, 5, 10]");
  const double b = spectral_radius(1.0e11, 0.3, "[5, 5, 10]");
  EXPECT_NEAR(b / a, 2.0, 1e-5);
}

// Far beyond Eq. B16 (c (1 + nu_p) = 3) the paper's lagged scheme diverges; relaxed with the
// factor that centres the spectrum, w = 2 / (2 - lambda_min - lambda_max), it runs stably and
// reaches the Appendix A shortening.
TEST(RelaxedLagging, StableBeyondTheLimitWithTheProposedFactor) {
  const double E = 3 * kKn * 1.33 / (kPi * kRho * 3.0);
  const std::vector<std::string> base = {"material.E_p=" + exact(E),
                                         "specimen.lattice.counts=[5, 5, 10]",
                                         "output.snapshot_every=1000000"};
  double omega = 0;
  {
    ddem::Simulation sim(MPI_COMM_WORLD, ddem::parse_scenario(example(), base));
    const auto spec = sim.lagged_spectrum();
    const double lo = std::min(spec.dominant, spec.other_end);
    const double hi = std::max(spec.dominant, spec.other_end);
    omega = std::min(1.0, 2.0 / (2.0 - lo - hi));
    EXPECT_GT(std::abs(spec.dominant), 1.0) << "beyond the lagged limit";
  }
  auto run = [&](double w, const std::string& name) {
    std::vector<std::string> o = base;
    o.push_back("lagged.relaxation=" + exact(w));
    o.push_back("output.directory=" + ddem::test::scratch_dir(name));
    return ddem::run_scenario(MPI_COMM_WORLD, ddem::parse_scenario(example(), o), true);
  };
  EXPECT_EQ(run(1.0, "relax_none").exit_code, 3) << "unrelaxed: unstable";
  const ddem::RunResult relaxed = run(omega, "relax_proposed");
  ASSERT_EQ(relaxed.exit_code, 0);
  const double k1 = kPi * E * kRho * kKn / (3 * kKn + kPi * E * kRho);
  const double k2 = 4 * kPi * E * kRho * kKn / (9 * kKn + 4 * kPi * E * kRho);
  const double dh = 7 * kF / k1 + 2 * kF / k2;  // Eq. A20 with 10 layers
  EXPECT_NEAR(relaxed.final_state.shortening, dh, 0.01 * dh);
}

}  // namespace

namespace {

// Plates touching the specimen at zero overlap (the Section 6.2 BCC specimen) must neither
// disturb the linearisation nor stall the converged solve: the contact set is frozen at the start
// of each solve (an unfrozen plate switches on and off between evaluations when its dashpot
// force outweighs the tiny elastic overlap of first contact).
TEST(FrozenTopology, PlatesTouchingAtZeroOverlap) {
  const std::string bcc = ddem::test::source_path("examples/stability/bcc_plates.yaml");
  auto radius = [&](const std::vector<std::string>& o) {
    ddem::Simulation sim(MPI_COMM_WORLD, ddem::parse_scenario(bcc, o));
    const auto spec = sim.lagged_spectrum();
    EXPECT_TRUE(spec.converged);
    return std::abs(spec.dominant);
  };
  const double with_plates = radius({});
  EXPECT_NEAR(with_plates, radius({"walls=[]"}), 1e-6 * with_plates);
  EXPECT_GT(with_plates, 0.3);

  const ddem::RunResult r = ddem::run_scenario(
      MPI_COMM_WORLD,
      ddem::parse_scenario(bcc, {"scheme=converged", "time.end=2.0e-6",
                                 "output.directory=" + ddem::test::scratch_dir("frozen_plates")}),
      true);
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_GE(r.final_state.solver_iterations, 1);
  EXPECT_GT(std::abs(r.final_state.wall_force.at(1).z), 0.0) << "the top plate pushes";
}

}  // namespace
