// Particle deformation creates contacts (paper Sections 1 and 3.5; docs/physics.md): a bonded
// column compressed along z expands laterally (particle Poisson effect, Eq. 26), closing a small
// gap to an unbonded neighbor. The column is squeezed from both ends and its middle particle is
// held, so the pair stays level. Detection must use the deformed overlap (Eq. 29-31): with rigid
// particles the same gap stays open.
#include <gtest/gtest.h>
#include <mpi.h>

#include <cstdio>
#include <fstream>
#include <string>

#include "ddem/solver/simulation.hpp"
#include "test_paths.hpp"

namespace {

using ddem::test::exact;

constexpr double kPi = 3.14159265358979323846;
// k_n / (E rho) = 0.1 keeps the lagged scheme well inside its limit (Eq. B16).
constexpr double kRho = 1e-3, kKn = 1e7, kE = 1e11, kNu = 0.45, kF = 500.0;

// Middle particle of the column: two contacts with force F give sigma_zz = -3F/(2 pi rho^2)
// (Eq. A7), so its radius along x grows by rho nu 3F/(2 pi E rho^2) (Eq. A21-A23).
double lateral_growth() { return kRho * kNu * 3 * kF / (2 * kPi * kE * kRho * kRho); }

std::string write_particles(const std::string& dir, double gap) {
  const std::string path = dir + "/particles.csv";
  int rank = 0;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  if (rank == 0) {
    std::ofstream f(path);
    f << "x,y,z,radius\n";
    for (int k = 0; k < 3; ++k) f << "0,0," << exact(2 * k * kRho) << "," << exact(kRho) << "\n";
    f << exact(2 * kRho + gap) << ",0," << exact(2 * kRho) << "," << exact(kRho) << "\n";
  }
  MPI_Barrier(MPI_COMM_WORLD);
  return path;
}

std::string scenario(const std::string& particles, bool deformable) {
  return "specimen: {file: " + particles +
         "}\n"
         "material:\n"
         "  density: 2500\n  kn: " +
         exact(kKn) +
         "\n  xi_n: 1.0\n"
         "  deformable: " +
         (deformable ? "true" : "false") + "\n  E_p: " + exact(kE) + "\n  nu_p: " + exact(kNu) +
         "\n"
         "damping: {alpha_t: 0.3}\n"
         "sets:\n"
         "  column: {ids: [0, 1, 2]}\n"
         "  bottom: {ids: [0]}\n"
         "  middle: {ids: [1]}\n"
         "  top: {ids: [2]}\n"
         "  neighbor: {ids: [3]}\n"
         "constraints:\n"
         "  - {set: column, fix: [x, y]}\n"
         "  - {set: middle, fix: [z]}\n"
         "  - {set: neighbor, fix: [x, y, z]}\n"
         "loads:\n"
         "  - {set: top, direction: [0, 0, -1], curve: [[0, 0], [1.0e-3, " +
         exact(kF) +
         "]]}\n"
         "  - {set: bottom, direction: [0, 0, 1], curve: [[0, 0], [1.0e-3, " +
         exact(kF) +
         "]]}\n"
         "time: {end: 1.5e-3}\n";
}

std::int64_t active_contacts_after_run(bool deformable, double gap) {
  const std::string dir = ddem::test::scratch_dir(deformable ? "deform_contact" : "rigid_contact");
  const ddem::Scenario sc =
      ddem::parse_scenario_text(scenario(write_particles(dir, gap), deformable), "contact.yaml");
  ddem::Simulation sim(MPI_COMM_WORLD, sc);
  EXPECT_EQ(sim.diagnostics().bonds_intact, 2) << "only the column is bonded";
  while (sim.time() < sc.time.end && !sim.unstable()) sim.step();
  EXPECT_FALSE(sim.unstable()) << sim.instability_message();
  return sim.diagnostics().contacts_active;
}

TEST(DeformationContact, LateralExpansionClosesGap) {
  const double gap = lateral_growth() / 3;  // about 3.6e-7 m, far above the bond tolerance
  EXPECT_EQ(active_contacts_after_run(true, gap), 3) << "two bonds plus the new contact";
  EXPECT_EQ(active_contacts_after_run(false, gap), 2) << "rigid: the gap stays open";
}

TEST(DeformationContact, GapLargerThanGrowthStaysOpen) {
  EXPECT_EQ(active_contacts_after_run(true, 2 * lateral_growth()), 2);
}

}  // namespace
