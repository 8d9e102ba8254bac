// Convergence of the lagged scheme (paper Section 3.7, Appendix B): the matrix-free estimate of
// the iteration matrix's spectral radius against Eq. B15 on the simple-cubic specimen, and the
// relaxed lagged scheme with the proposed factor running stably far beyond Eq. B16.
#include <gtest/gtest.h>
#include <mpi.h>

#include <algorithm>
#include <cmath>
#include <sstream>
#include <string>

#include "ddem/analysis/lattice_limit.hpp"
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

// Closed-form limits of infinite nearest-neighbour lattices (docs/schemes.md, "Closed-form
// limits of infinite lattices"): rho(B) = c max over the uniform strain modes, c = 3 k_n / (pi
// E_p rho). A finite lattice is a part of the infinite one with contacts missing at its surface,
// so its rho(B) is below the closed form and approaches it as 1 / n^2 (n particles along an
// edge); the extrapolation of n = 6 and n = 10 to n -> infinity meets the closed form.
namespace {

constexpr double kEc1 = 3 * kKn / (kPi * kRho);  // E_p that makes c = 1

// gap_tolerance: the bonds' reach (bcc_plates.yaml's 1e-3 bonds the nearest neighbours only).
double lattice_radius(const std::string& type, double nu, int n, double gap_tolerance) {
  const std::string counts =
      "[" + std::to_string(n) + ", " + std::to_string(n) + ", " + std::to_string(n) + "]";
  const ddem::Scenario sc = ddem::parse_scenario(
      ddem::test::source_path("examples/stability/bcc_plates.yaml"),
      {"walls=[]", "specimen.lattice.type=" + type, "specimen.lattice.counts=" + counts,
       "material.E_p=" + exact(kEc1), "material.nu_p=" + exact(nu),
       "material.bond.gap_tolerance=" + exact(gap_tolerance)});
  ddem::Simulation sim(MPI_COMM_WORLD, sc);
  const auto spec = sim.lagged_spectrum(6000);
  EXPECT_TRUE(spec.converged) << type << ", nu_p = " << nu << ", n = " << n;
  EXPECT_LT(spec.dominant, 0.0) << "the eigenvalues are negative";
  return std::abs(spec.dominant);
}

struct LatticeCase {
  const char* type;
  ddem::LatticeType t;
  double nu;
  int shells = 1;               // neighbour shells bonded
  double gap_tolerance = 1e-3;  // that bonds them (the shells' gaps: lattice_shell_gap)
};
class LatticeLimit : public ::testing::TestWithParam<LatticeCase> {};

TEST_P(LatticeLimit, FiniteLatticesApproachTheClosedForm) {
  const auto [type, t, nu, shells, tolerance] = GetParam();
  const ddem::LatticeBonding bonding{t, shells};
  const double closed = ddem::lattice_spectral_radius(bonding, kKn, kEc1, nu, kRho);
  ASSERT_NEAR(closed, ddem::lattice_radius_factor(bonding, nu), 1e-12) << "c = 1";
  const double small = lattice_radius(type, nu, 6, tolerance),
               large = lattice_radius(type, nu, 10, tolerance);
  EXPECT_LE(large, closed * (1 + 1e-5)) << "a finite lattice cannot exceed the infinite one";
  EXPECT_LT(small, large) << "more particles, fewer missing contacts per particle";
  // Bonds reaching further lose more of their contacts at the surface (n = 10: 3.2-3.9% below).
  const double near = shells == 1 ? 0.03 : 0.05;
  EXPECT_NEAR(large, closed, near * closed) << "n = 10 within " << 100 * near << "%";
  const double extrapolated = (100 * large - 36 * small) / 64;  // error ~ 1 / n^2
  EXPECT_NEAR(extrapolated, closed, 0.005 * closed) << "extrapolated to n -> infinity: 0.5%";
}

// Simple cubic (Eq. B15); body-centred cubic on both sides of nu_p = 1/8, where its volumetric
// and shear modes cross and its stable range of k_n / (E_p rho) peaks; face-centred cubic on both
// sides of nu_p = 1/5. Bonds that reach further: body-centred cubic with its second neighbours
// (0.309 rho apart) on both sides of nu_p = 4/17, where its modes cross, and with its third
// (1.266 rho); simple cubic with its second (0.828 rho) on both sides of nu_p = 1/5.
INSTANTIATE_TEST_SUITE_P(
    ClosedForm, LatticeLimit,
    ::testing::Values(
        LatticeCase{"simple_cubic", ddem::LatticeType::simple_cubic, 0.1},
        LatticeCase{"body_centred_cubic", ddem::LatticeType::body_centred_cubic, 0.01},
        LatticeCase{"body_centred_cubic", ddem::LatticeType::body_centred_cubic, 0.125},
        LatticeCase{"body_centred_cubic", ddem::LatticeType::body_centred_cubic, 0.3},
        LatticeCase{"body_centred_cubic", ddem::LatticeType::body_centred_cubic, 0.49},
        LatticeCase{"face_centred_cubic", ddem::LatticeType::face_centred_cubic, 0.01},
        LatticeCase{"face_centred_cubic", ddem::LatticeType::face_centred_cubic, 0.3},
        LatticeCase{"body_centred_cubic", ddem::LatticeType::body_centred_cubic, 0.01, 2, 0.35},
        LatticeCase{"body_centred_cubic", ddem::LatticeType::body_centred_cubic, 0.3, 2, 0.35},
        LatticeCase{"body_centred_cubic", ddem::LatticeType::body_centred_cubic, 0.3, 3, 1.3},
        LatticeCase{"simple_cubic", ddem::LatticeType::simple_cubic, 0.1, 2, 0.9},
        LatticeCase{"simple_cubic", ddem::LatticeType::simple_cubic, 0.3, 2, 0.9}));

// The closed form's shape: B15 for simple cubic; for BCC the limit of x = k_n / (E_p rho) peaks
// at nu_p = 1/8 (x = pi / 3), and Eq. B16 promises more than the BCC lattice gives below
// nu_p = 1/11 only.
TEST(LatticeLimit, ShapeOfTheBodyCentredLimit) {
  using ddem::LatticeType;
  for (double nu : {0.01, 0.2, 0.33, 0.49})
    EXPECT_NEAR(ddem::lattice_spectral_radius(LatticeType::simple_cubic, kKn, 2e11, nu, kRho),
                b15(2e11, nu), 1e-12 * b15(2e11, nu));
  const auto x_bcc = [](double nu) {
    return ddem::lattice_x_limit(LatticeType::body_centred_cubic, nu);
  };
  EXPECT_NEAR(x_bcc(0.125), kPi / 3, 1e-12);
  EXPECT_LT(x_bcc(0.12), x_bcc(0.125));
  EXPECT_LT(x_bcc(0.13), x_bcc(0.125));
  const auto x_b16 = [](double nu) { return kPi / 3 / (1 + nu); };
  EXPECT_LT(x_bcc(1.0 / 11 - 1e-3), x_b16(1.0 / 11 - 1e-3)) << "B16 unconservative below 1/11";
  EXPECT_GT(x_bcc(1.0 / 11 + 1e-3), x_b16(1.0 / 11 + 1e-3));
}

// A 6 x 6 x 6 BCC specimen between the plates of bcc_plates.yaml with the given E_p, nu_p and
// bonds, run until it diverges (at most 20,000 steps): its instability message, empty if it did
// not diverge.
std::string diverging_bcc_message(double E, double nu, const std::string& bonds,
                                  const std::string& dir) {
  const ddem::Scenario sc = ddem::parse_scenario(
      ddem::test::source_path("examples/stability/bcc_plates.yaml"),
      {"specimen.lattice.counts=[6, 6, 6]", "material.E_p=" + exact(E),
       "material.nu_p=" + exact(nu), "time.end=1.0e-3",
       "walls=[{name: bottom_plate, point: [0, 0, -1.0e-3], normal: [0, 0, 1], kn: 1.0e7, "
       "xi_n: 1.3}, {name: top_plate, point: [0, 0, " +
           exact(5 * 4 * kRho / std::sqrt(3.0) + kRho) +
           "], normal: [0, 0, -1], velocity: [0, 0, -0.05], kn: 1.0e7, xi_n: 1.3}]",
       "material.bond=" + bonds, "output.directory=" + ddem::test::scratch_dir(dir)});
  ddem::Simulation sim(MPI_COMM_WORLD, sc);
  for (int k = 0; k < 20000 && !sim.unstable(); ++k) sim.step();
  return sim.unstable() ? sim.instability_message() : std::string();
}

// The message of a diverging BCC run names the BCC criterion, not Eq. B16: at nu_p = 0.01 and
// x = k_n / (E_p rho) = 0.9, Eq. B16 gives 0.868 (< 1, "stable") while the BCC lattice has
// rho(B) = 1.12 (the 6 x 6 x 6 specimen 1.06): the lagged run diverges.
TEST(InstabilityMessage, NamesTheCriterionOfTheLattice) {
  const double nu = 0.01, E = kKn / (0.9 * kRho);
  ASSERT_LT(b15(E, nu), 1.0);
  const std::string msg =
      diverging_bcc_message(E, nu, "{enabled: true, gap_tolerance: 1.0e-3}", "bcc_unstable");
  ASSERT_FALSE(msg.empty()) << "rho(B) > 1: the lagged run must diverge";
  const double closed =
      ddem::lattice_spectral_radius(ddem::LatticeType::body_centred_cubic, kKn, E, nu, kRho);
  std::ostringstream number;
  number << closed;
  EXPECT_NE(msg.find("body-centred cubic"), std::string::npos) << msg;
  EXPECT_NE(msg.find("max(8 (1 + nu_p) / 9, 4 (1 - 2 nu_p) / 3) = " + number.str()),
            std::string::npos)
      << msg;
  EXPECT_EQ(msg.find("B16"), std::string::npos) << "Eq. B16 is no criterion for BCC: " << msg;
  EXPECT_NE(msg.find("ddem stability"), std::string::npos) << msg;
}

// With bonds to the second neighbours as well (gap_tolerance 0.35 > 0.309) the BCC lattice's
// volumetric mode has 7 (1 - 2 nu_p) / 3: at nu_p = 0.01 and x = 0.6 the nearest-neighbour form
// gives rho(B) = 0.75 ("stable"), the second-neighbour one 1.31 (the 6 x 6 x 6 specimen about
// 1.2, with the plates), and the run diverges. Its message gives the second-neighbour criterion.
TEST(InstabilityMessage, NamesTheBondsReach) {
  const double nu = 0.01, E = kKn / (0.6 * kRho);
  const ddem::LatticeBonding second{ddem::LatticeType::body_centred_cubic, 2};
  ASSERT_LT(ddem::lattice_spectral_radius(ddem::LatticeType::body_centred_cubic, kKn, E, nu, kRho),
            1.0);
  const double closed = ddem::lattice_spectral_radius(second, kKn, E, nu, kRho);
  ASSERT_GT(closed, 1.0);
  const std::string msg = diverging_bcc_message(
      E, nu, "{enabled: true, gap_tolerance: 0.35, reference: initial}", "bcc_second_unstable");
  ASSERT_FALSE(msg.empty()) << "rho(B) > 1: the lagged run must diverge";
  std::ostringstream number;
  number << closed;
  EXPECT_NE(msg.find("body-centred cubic (bonds to the second neighbours)"), std::string::npos)
      << msg;
  EXPECT_NE(msg.find("max(1 + nu_p, 7 (1 - 2 nu_p) / 3) = " + number.str()), std::string::npos)
      << msg;
}

}  // namespace
