// Bond creation at t = 0 (Simulation::start, ContactStore::create_bonds): every pair within
// bond.gap_tolerance is bonded, also where the tolerance reaches beyond the neighbour skin (the
// skin is raised to the tolerance's reach, Simulation::neighbor_skin), and the count is the same
// on any number of ranks. A body-centred cubic lattice of n^3 corners and (n - 1)^3 cell centres
// has 8 (n - 1)^3 nearest-neighbour pairs (touching) and 3 n^2 (n - 1) + 3 (n - 1)^2 (n - 2)
// second-neighbour pairs along the cell edges (0.309 rho apart); its third neighbours are
// 1.266 rho apart.
#include <gtest/gtest.h>
#include <mpi.h>

#include <string>
#include <vector>

#include "ddem/io/scenario.hpp"
#include "ddem/solver/simulation.hpp"
#include "test_paths.hpp"

namespace {

constexpr int kN = 6;
constexpr std::int64_t kNearest = 8 * (kN - 1) * (kN - 1) * (kN - 1);
constexpr std::int64_t kSecond = 3 * kN * kN * (kN - 1) + 3 * (kN - 1) * (kN - 1) * (kN - 2);

ddem::Scenario bcc(const std::string& tolerance, bool deformable, const std::string& dir) {
  return ddem::parse_scenario(
      ddem::test::source_path("examples/stability/bcc_plates.yaml"),
      {"specimen.lattice.counts=[6, 6, 6]", "walls=[]",
       "material.bond={enabled: true, gap_tolerance: " + tolerance + ", reference: initial}",
       std::string("material.deformable=") + (deformable ? "true" : "false"),
       "output.directory=" + ddem::test::scratch_dir(dir)});
}

std::int64_t bonds(const ddem::Scenario& sc, double* skin = nullptr) {
  ddem::Simulation sim(MPI_COMM_WORLD, sc);
  if (skin) *skin = sim.neighbor_skin();
  return sim.diagnostics().bonds_intact;
}

TEST(Bonds, NearestNeighboursWithinTheDefaultSkin) {
  double skin = 0;
  EXPECT_EQ(bonds(bcc("1.0e-3", true, "bonds_nearest"), &skin), kNearest);
  EXPECT_DOUBLE_EQ(skin, 0.2e-3) << "neighbor.skin 0.2 of the radius, not raised";
  EXPECT_EQ(bonds(bcc("0.30", true, "bonds_030")), kNearest) << "0.30 < 0.309: nearest only";
}

// The default skin (0.2 rho) with the strain margin (2 x 0.02 rho) reaches gaps of 0.24 rho: the
// second neighbours need the skin raised, deformable or rigid (no margin).
TEST(Bonds, SecondNeighboursBeyondTheDefaultSkin) {
  for (bool deformable : {true, false}) {
    double skin = 0;
    EXPECT_EQ(bonds(bcc("0.35", deformable, "bonds_second"), &skin), kNearest + kSecond)
        << (deformable ? "deformable" : "rigid");
    EXPECT_GT(skin, 0.309e-3 - (deformable ? 0.04e-3 : 0.0));
  }
}

}  // namespace
