// Rigid plates: a bonded simple-cubic block compressed between a fixed bottom plate and a top
// plate driven at constant velocity. Quasi-statically the plate force is the travel times the
// stiffness of the columns, each a chain of springs in series (closed form below), for rigid
// and for deformable particles; the two plates carry equal and opposite forces.
#include <gtest/gtest.h>
#include <mpi.h>

#include <cmath>
#include <cstdio>
#include <string>

#include "ddem/io/scenario.hpp"
#include "ddem/run/runner.hpp"
#include "test_paths.hpp"

namespace {

using ddem::test::exact;

constexpr double kPi = 3.14159265358979323846;
constexpr double kRho = 1e-3, kKn = 1e6, kKw = 1e7, kE = 5e9;
constexpr int kSide = 3, kLayers = 6;
constexpr double kVelocity = 2e-3, kEnd = 5e-3;  // m/s, s: plate travel 1e-5 m

std::string plates_scenario(bool deformable, const std::string& out) {
  const double top = (kLayers - 1) * 2 * kRho + kRho;  // top plate touches the top layer
  return "specimen:\n"
         "  lattice: {type: simple_cubic, counts: [" +
         std::to_string(kSide) + ", " + std::to_string(kSide) + ", " + std::to_string(kLayers) +
         "], radius: " + exact(kRho) +
         "}\n"
         "material:\n"
         "  density: 2500\n  kn: " +
         exact(kKn) +
         "\n  kt_over_kn: 0.2\n  xi_n: 0.7\n  xi_t: 0.7\n"
         "  deformable: " +
         (deformable ? "true" : "false") + "\n  E_p: " + exact(kE) +
         "\n  nu_p: 0.25\n"
         "damping: {alpha_t: 0.1, alpha_r: 0.1}\n"
         "walls:\n"
         "  - {name: bottom, point: [0, 0, " +
         exact(-kRho) + "], normal: [0, 0, 1], kn: " + exact(kKw) +
         ", xi_n: 0.7}\n"
         "  - {name: top, point: [0, 0, " +
         exact(top) + "], normal: [0, 0, -1], velocity: [0, 0, " + exact(-kVelocity) +
         "], kn: " + exact(kKw) +
         ", xi_n: 0.7}\n"
         "time: {end: " +
         exact(kEnd) +
         "}\n"
         "output: {directory: " +
         out + ", snapshot_every: 1000000, progress: false}\n";
}

// Stiffness of one column between the plates: 2 wall springs, n - 1 contact springs and, for
// deformable particles, 2 n half-particle springs k_p = 2 pi E rho / 3 (paper Eq. A10; every
// particle has two loaded contacts, so each behaves like an internal one of Appendix A).
double column_stiffness(bool deformable) {
  double compliance = 2 / kKw + (kLayers - 1) / kKn;
  if (deformable) compliance += 2 * kLayers / (2 * kPi * kE * kRho / 3);
  return 1 / compliance;
}

class Plates : public ::testing::TestWithParam<bool> {};

TEST_P(Plates, ForceMatchesSpringsInSeries) {
  const bool deformable = GetParam();
  const std::string out = ddem::test::scratch_dir(deformable ? "plates_ddem" : "plates_rigid");
  const ddem::Scenario sc =
      ddem::parse_scenario_text(plates_scenario(deformable, out), "plates.yaml");
  const ddem::RunResult r = ddem::run_scenario(MPI_COMM_WORLD, sc, true);
  ASSERT_EQ(r.exit_code, 0);
  const ddem::Diagnostics& d = r.final_state;
  ASSERT_EQ(d.wall_force.size(), 2u);
  const double travel = d.wall_travel[1];
  EXPECT_NEAR(travel, kVelocity * d.time, 1e-12);
  const double expected = kSide * kSide * column_stiffness(deformable) * travel;
  // Particles push the bottom plate down (-z) and the top plate up (+z).
  EXPECT_NEAR(d.wall_force[1].z, expected, 0.02 * expected);
  EXPECT_NEAR(-d.wall_force[0].z, expected, 0.02 * expected);
  EXPECT_NEAR(d.wall_force[1].z + d.wall_force[0].z, 0.0, 0.01 * expected) << "equilibrium";
  EXPECT_EQ(d.bonds_broken, 0);
}

INSTANTIATE_TEST_SUITE_P(RigidAndDeformable, Plates, ::testing::Values(false, true),
                         [](const auto& info) { return info.param ? "deformable" : "rigid"; });

}  // namespace
