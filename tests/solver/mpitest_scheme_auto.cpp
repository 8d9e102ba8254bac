// `scheme: auto` (Simulation::SchemeChoice): the choice at t = 0 from the lagged iteration
// matrix's spectrum. On a 5 x 5 x 10 simple-cubic specimen rho(B) is at most Eq. B15's
// 3 k_n (1 + nu_p) / (pi E_p rho) for the infinite lattice and within 6% below it (fewer
// contacts per particle at the faces), and scales with 1 / E_p, so E_p picks the case:
// plain lagged below kAutoLaggedLimit, relaxed lagged with the proposed factor above it, and the
// converged scheme where no relaxation in (0, 1] contracts by kAutoRelaxedLimit per step. A run
// with the choice is the run with the chosen scheme written out, bit for bit, and a restart
// continues with the choice stored in the checkpoint.
#include <gtest/gtest.h>
#include <mpi.h>

#include <cmath>
#include <string>
#include <vector>

#include "ddem/io/checkpoint.hpp"
#include "ddem/io/scenario.hpp"
#include "ddem/solver/simulation.hpp"
#include "sim_probe.hpp"
#include "test_paths.hpp"

namespace {

using ddem::Scheme;
using ddem::Simulation;
using ddem::test::exact;
constexpr double kPi = 3.14159265358979323846;
constexpr double kKn = 1e8, kRho = 1e-3, kNu = 0.33;

// E_p at which Eq. B15 gives the spectral radius `rho`.
double modulus_for(double rho) { return 3 * kKn * (1 + kNu) / (kPi * kRho * rho); }

ddem::Scenario scenario(double E, const std::string& scheme, std::vector<std::string> sets = {}) {
  // Appended one by one: GCC 12's -Warray-bounds misfires on `"literal" + std::string` here.
  std::string modulus = "material.E_p=", choice = "scheme=";
  modulus += exact(E);
  choice += scheme;
  sets.insert(sets.end(), {modulus, choice, "specimen.lattice.counts=[5, 5, 10]", "time.end=4e-5"});
  return ddem::parse_scenario(
      ddem::test::source_path("examples/simple_cubic/deformable_E2.0e11.yaml"), sets);
}

std::vector<double> positions(const Simulation& sim) { return ddem::test::positions_by_gid(sim); }

void advance(Simulation& sim, int steps) {
  for (int s = 0; s < steps; ++s) sim.step();
}

TEST(SchemeAuto, ExplicitSchemesAreNotAutomatic) {
  Simulation sim(MPI_COMM_WORLD, scenario(2.0e11, "lagged"));
  EXPECT_FALSE(sim.scheme_choice().automatic);
  EXPECT_EQ(sim.scheme_choice().scheme, Scheme::lagged);
}

// rho(B) = 0.6 by Eq. B15: the paper's scheme.
TEST(SchemeAuto, PlainLaggedWellInsideTheLimit) {
  Simulation sim(MPI_COMM_WORLD, scenario(modulus_for(0.6), "auto"));
  const auto& c = sim.scheme_choice();
  EXPECT_TRUE(c.automatic);
  EXPECT_EQ(c.scheme, Scheme::lagged);
  EXPECT_EQ(c.relaxation, 1.0);
  EXPECT_LE(c.spectral_radius, 0.6 * (1 + 1e-6));
  EXPECT_GE(c.spectral_radius, 0.94 * 0.6);
  EXPECT_NE(c.reason.find("rho(B)"), std::string::npos) << c.reason;
}

// rho(B) = 3 (c (1 + nu_p) = 3, far beyond Eq. B16): relaxed lagging with the proposed factor,
// bitwise the run of `scheme: lagged` with that relaxation written out.
TEST(SchemeAuto, RelaxedLaggedBeyondTheLimitIsTheExplicitRelaxedRun) {
  const double E = modulus_for(3.0);
  Simulation automatic(MPI_COMM_WORLD, scenario(E, "auto"));
  const auto c = automatic.scheme_choice();
  ASSERT_EQ(c.scheme, Scheme::lagged);
  ASSERT_LT(c.relaxation, 1.0);
  // The simple-cubic spectrum is negative: w = 2 / (2 - lambda_min - lambda_max) < 2 / (2 + 3).
  EXPECT_GT(c.relaxation, 2.0 / (2 + 3.0 * 1.03) * 0.999);
  EXPECT_LE(c.relaxed_factor, Simulation::kAutoRelaxedLimit);
  EXPECT_LE(c.spectral_radius, 3.0 * (1 + 1e-6));
  EXPECT_GE(c.spectral_radius, 0.94 * 3.0);
  Simulation explicit_run(MPI_COMM_WORLD,
                          scenario(E, "lagged", {"lagged.relaxation=" + exact(c.relaxation)}));
  advance(automatic, 300);
  advance(explicit_run, 300);
  EXPECT_EQ(positions(automatic), positions(explicit_run));
}

// rho(B) = 200: relaxation contracts by 1 - w (1 - lambda_max) > 0.9 per step at best (the
// spectrum reaches near 0), so the converged scheme runs, and it stays bounded.
TEST(SchemeAuto, ConvergedWhereNoRelaxationContractsEnough) {
  Simulation sim(MPI_COMM_WORLD, scenario(modulus_for(200.0), "auto"));
  const auto& c = sim.scheme_choice();
  EXPECT_EQ(c.scheme, Scheme::converged);
  EXPECT_GT(c.relaxed_factor, Simulation::kAutoRelaxedLimit);
  advance(sim, 100);
  EXPECT_TRUE(sim.healthy()) << sim.instability_message();
  EXPECT_GT(sim.solver_iterations_total(), 0) << "the converged scheme's solver ran";
}

// A restart continues with the choice of the run that wrote the checkpoint (no new estimate),
// bit for bit; an explicit scheme may take over from it, but a checkpoint of an explicit scheme
// is refused for `scheme: auto`.
TEST(SchemeAuto, RestartKeepsTheStoredChoice) {
  const std::string dir = ddem::test::scratch_dir("scheme_auto_restart");
  const std::string ck = dir + "/auto.h5";
  const ddem::Scenario sc = scenario(modulus_for(3.0), "auto");
  std::vector<double> reference;
  double relaxation = 0;
  {
    Simulation sim(MPI_COMM_WORLD, sc);
    relaxation = sim.scheme_choice().relaxation;
    advance(sim, 200);
    reference = positions(sim);
  }
  {
    Simulation sim(MPI_COMM_WORLD, sc);
    advance(sim, 80);
    ddem::write_checkpoint(MPI_COMM_WORLD, ck, sim.checkpoint_state());
  }
  Simulation resumed(MPI_COMM_WORLD, sc, ddem::read_checkpoint_slice(MPI_COMM_WORLD, ck));
  EXPECT_EQ(resumed.scheme_choice().relaxation, relaxation);
  EXPECT_NE(resumed.scheme_choice().reason.find("checkpoint"), std::string::npos);
  advance(resumed, 120);
  EXPECT_EQ(positions(resumed), reference);

  // An explicit scheme may take over from the stored choice; the switch is recorded.
  ddem::Scenario lagged = sc;
  lagged.scheme = Scheme::lagged;
  const Simulation switched(MPI_COMM_WORLD, lagged,
                            ddem::read_checkpoint_slice(MPI_COMM_WORLD, ck));
  EXPECT_EQ(switched.scheme_choice().scheme, Scheme::lagged);
  EXPECT_EQ(switched.scheme_choice().switched_from.rfind("auto:", 0), 0u)
      << switched.scheme_choice().switched_from;
  EXPECT_EQ(switched.scheme_choice().switched_at_step, 80);
  const std::string explicit_ck = dir + "/lagged.h5";
  {
    Simulation sim(MPI_COMM_WORLD, scenario(modulus_for(0.6), "lagged"));
    ddem::write_checkpoint(MPI_COMM_WORLD, explicit_ck, sim.checkpoint_state());
  }
  EXPECT_THROW(Simulation(MPI_COMM_WORLD, scenario(modulus_for(0.6), "auto"),
                          ddem::read_checkpoint_slice(MPI_COMM_WORLD, explicit_ck)),
               ddem::InputError);
}

// `auto` chooses the relaxation: one given with it is an input error naming the key.
TEST(SchemeAuto, AGivenRelaxationIsRefused) {
  try {
    (void)scenario(2.0e11, "auto", {"lagged.relaxation=0.5"});
    FAIL() << "lagged.relaxation with scheme: auto was accepted";
  } catch (const ddem::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("relaxation"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("auto"), std::string::npos) << e.what();
  }
}

}  // namespace
