// Results do not depend on the number of ranks: the same deformable, bonded, loaded lattice run
// on all ranks of MPI_COMM_WORLD and on rank 0 alone (MPI_COMM_SELF) gives bitwise identical
// positions, velocities and strains. (Pairs are computed in canonical orientation and each
// particle's sums run in partner-id order, so nothing depends on the decomposition.)
#include <gtest/gtest.h>
#include <mpi.h>

#include <cstring>
#include <map>
#include <vector>

#include "ddem/simulation.hpp"

namespace {

const char* kScenario = R"(
specimen:
  lattice: {type: simple_cubic, counts: [5, 4, 7], radius: 1.0e-3}
material: {density: 7800, kn: 1.0e8, kt_over_kn: 0.3, xi_n: 0.5, xi_t: 0.2, friction: 0.4,
           deformable: true, E_p: 2.0e11, nu_p: 0.3,
           bond: {normal_strength: 2.0e3, shear_strength: 1.5e3}}
damping: {alpha_t: 0.05, alpha_r: 0.05}
sets:
  top: {layer: {axis: z, side: max}}
  bottom: {layer: {axis: z, side: min}}
  corner: {box: {min: [0.0, 0.0, 0.0], max: [1.0, 1.0, 1.0]}}
constraints: [{set: bottom, fix: [x, y, z]}]
loads:
  - {set: top, direction: [0.3, 0.1, -1], curve: [[0, 0], [2.0e-5, 3.0e3]]}
  - {set: corner, direction: [1, 0, 0], curve: [[0, 0], [2.0e-5, 500]]}
time: {end: 3.0e-5}
)";

// gid -> (x, v, strain) of every particle, on rank 0 of comm.
std::map<long long, std::vector<double>> collect(const ddem::Simulation& sim, MPI_Comm comm) {
  const ddem::ParticleStore& p = sim.particles();
  std::vector<double> mine;
  for (std::size_t i = 0; i < p.n_owned; ++i) {
    double gid;
    const long long g = p.gid[i];
    std::memcpy(&gid, &g, sizeof gid);
    const ddem::Sym3& e = p.strain[i];
    mine.insert(mine.end(), {gid, p.x[i].x, p.x[i].y, p.x[i].z, p.v[i].x, p.v[i].y, p.v[i].z, e.xx,
                             e.yy, e.zz, e.xy, e.yz, e.xz});
  }
  int size = 1, rank = 0;
  MPI_Comm_size(comm, &size);
  MPI_Comm_rank(comm, &rank);
  int n = static_cast<int>(mine.size());
  std::vector<int> counts(size), displs(size, 0);
  MPI_Gather(&n, 1, MPI_INT, counts.data(), 1, MPI_INT, 0, comm);
  for (int r = 1; r < size; ++r) displs[r] = displs[r - 1] + counts[r - 1];
  std::vector<double> all(rank == 0 ? displs[size - 1] + counts[size - 1] : 0);
  MPI_Gatherv(mine.data(), n, MPI_DOUBLE, all.data(), counts.data(), displs.data(), MPI_DOUBLE, 0,
              comm);
  std::map<long long, std::vector<double>> out;
  for (std::size_t k = 0; k + 13 <= all.size(); k += 13) {
    long long g;
    std::memcpy(&g, &all[k], sizeof g);
    out[g] = std::vector<double>(all.begin() + k + 1, all.begin() + k + 13);
  }
  return out;
}

std::map<long long, std::vector<double>> run(MPI_Comm comm, long long* broken) {
  const ddem::Scenario sc = ddem::parse_scenario_text(kScenario, "invariance.yaml");
  ddem::Simulation sim(comm, sc);
  while (sim.time() < sc.time.end && !sim.unstable()) sim.step();
  EXPECT_FALSE(sim.unstable()) << sim.instability_message();
  *broken = sim.diagnostics().bonds_broken;
  return collect(sim, comm);
}

TEST(RankInvariance, BitwiseEqualToOneRank) {
  int rank = 0;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  long long broken_n = 0, broken_1 = 0;
  const auto distributed = run(MPI_COMM_WORLD, &broken_n);
  if (rank != 0) return;
  const auto single = run(MPI_COMM_SELF, &broken_1);
  EXPECT_GT(broken_1, 0) << "the load is meant to break some bonds";
  EXPECT_EQ(broken_n, broken_1);
  ASSERT_EQ(distributed.size(), single.size());
  ASSERT_EQ(single.size(), 140u);
  for (const auto& [gid, values] : single) {
    const auto it = distributed.find(gid);
    ASSERT_NE(it, distributed.end()) << gid;
    for (std::size_t k = 0; k < values.size(); ++k)
      ASSERT_EQ(std::memcmp(&values[k], &it->second[k], sizeof(double)), 0)
          << "particle " << gid << " component " << k << ": " << values[k] << " vs "
          << it->second[k];
  }
}

}  // namespace
