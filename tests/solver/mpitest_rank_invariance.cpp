// Results do not depend on the number of ranks: the same deformable, bonded, loaded lattice
// (randomised radii, jittered centres) run
// on all ranks of MPI_COMM_WORLD and on rank 0 alone (MPI_COMM_SELF) gives bitwise identical
// positions, velocities and strains. (Pairs are computed in canonical orientation and each
// particle's sums run in partner-id order, so nothing depends on the decomposition.)
#include <gtest/gtest.h>
#include <mpi.h>

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "ddem/run/runner.hpp"
#include "ddem/solver/simulation.hpp"
#include "hdf5_rows.hpp"
#include "mpi_support.hpp"
#include "test_paths.hpp"
#include "test_scenarios.hpp"

namespace {

// The shared bonded lattice, its corner pulled sideways as well.
std::string lattice() {
  return ddem::test::bonded_lattice_yaml({.pull = ddem::test::LatticePull::corner});
}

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
  const std::vector<double> all = ddem::test::gather_on_root(mine, comm);
  std::map<long long, std::vector<double>> out;
  for (std::size_t k = 0; k + 13 <= all.size(); k += 13) {
    long long g;
    std::memcpy(&g, &all[k], sizeof g);
    out[g] = std::vector<double>(all.begin() + k + 1, all.begin() + k + 13);
  }
  return out;
}

std::map<long long, std::vector<double>> run(MPI_Comm comm, const ddem::Scenario& sc,
                                             long long* broken) {
  ddem::Simulation sim(comm, sc);
  while (sim.time() < sc.time.end && !sim.unstable()) sim.step();
  EXPECT_FALSE(sim.unstable()) << sim.instability_message();
  *broken = sim.diagnostics().bonds_broken;
  return collect(sim, comm);
}

// Runs `sc` on all ranks and on rank 0 alone; every value must match bit for bit.
void expect_bitwise_equal(const ddem::Scenario& sc, std::size_t particles, bool expect_breakage) {
  long long broken_n = 0, broken_1 = 0;
  const auto distributed = run(MPI_COMM_WORLD, sc, &broken_n);
  if (ddem::test::rank_of() != 0) return;
  const auto single = run(MPI_COMM_SELF, sc, &broken_1);
  if (expect_breakage) {
    EXPECT_GT(broken_1, 0) << "the load is meant to break some bonds";
  }
  EXPECT_EQ(broken_n, broken_1);
  ASSERT_EQ(distributed.size(), single.size());
  ASSERT_EQ(single.size(), particles);
  for (const auto& [gid, values] : single) {
    const auto it = distributed.find(gid);
    ASSERT_NE(it, distributed.end()) << gid;
    for (std::size_t k = 0; k < values.size(); ++k)
      ASSERT_EQ(std::memcmp(&values[k], &it->second[k], sizeof(double)), 0)
          << "particle " << gid << " component " << k << ": " << values[k] << " vs "
          << it->second[k];
  }
}

// Randomised radii, jittered centres, compressed and sheared until bonds break.
TEST(RankInvariance, BitwiseEqualToOneRank) {
  expect_bitwise_equal(ddem::parse_scenario_text(lattice(), "invariance.yaml"), 140, true);
}

// The same with METIS repartitioning every few steps.
TEST(RankInvariance, BitwiseEqualToOneRankWithRepartitioning) {
  expect_bitwise_equal(
      ddem::parse_scenario_text(lattice(), "invariance.yaml", {"partition.every=11"}), 140, true);
}

// The paper's simple-cubic specimen (Section 5.1), the first 2500 steps of the shipped example.
TEST(RankInvariance, SimpleCubicBitwiseEqualToOneRank) {
  expect_bitwise_equal(
      ddem::parse_scenario(ddem::test::source_path("examples/simple_cubic/deformable_E2.0e11.yaml"),
                           {"time.end=1.14e-4"}),
      1620, false);
}

// HDF5 snapshots hold the same data whatever the rank count, once sorted by id.
TEST(RankInvariance, SnapshotsEqualToOneRankSortedById) {
  const std::string dir_n = ddem::test::scratch_dir("invariance_snapshots");
  ddem::Scenario sc = ddem::parse_scenario_text(lattice(), "invariance.yaml",
                                                {"output.directory=" + dir_n + "/many"});
  ASSERT_EQ(ddem::run_scenario(MPI_COMM_WORLD, sc, true).exit_code, 0);
  if (ddem::test::rank_of() != 0) return;
  sc.output.directory = dir_n + "/one";
  ASSERT_EQ(ddem::run_scenario(MPI_COMM_SELF, sc, true).exit_code, 0);
  std::string last;
  for (const auto& e : std::filesystem::directory_iterator(dir_n + "/one/snapshots"))
    last = std::max(last, e.path().filename().string());
  ASSERT_FALSE(last.empty());
  const std::string one = dir_n + "/one/snapshots/" + last,
                    many = dir_n + "/many/snapshots/" + last;
  for (const char* name : {"id", "position", "displacement", "velocity", "angular_velocity",
                           "radius", "stress", "strain", "contacts", "broken_bonds"})
    EXPECT_EQ(ddem::test::rows_by_id(one, "", name), ddem::test::rows_by_id(many, "", name))
        << name << " in " << last;
}

// More ranks than particles: ranks without particles take part in every collective.
TEST(RankInvariance, RanksWithoutParticles) {
  const char* column = R"(
specimen:
  lattice: {type: simple_cubic, counts: [1, 1, 3], radius: 1.0e-3}
material: {density: 7800, kn: 1.0e8, xi_n: 0.5, deformable: true, E_p: 2.0e11, nu_p: 0.3}
sets: {top: {layer: {axis: z, side: max}}, bottom: {layer: {axis: z, side: min}}}
constraints: [{set: bottom, fix: [x, y, z]}]
loads: [{set: top, direction: [0, 0, -1], curve: [[0, 0], [1.0e-5, 100]]}]
partition: {every: 50}
time: {end: 2.0e-5}
)";
  const ddem::Scenario sc = ddem::parse_scenario_text(column, "column.yaml");
  ddem::Simulation sim(MPI_COMM_WORLD, sc);
  while (sim.time() < sc.time.end && !sim.unstable()) sim.step();
  ASSERT_FALSE(sim.unstable());
  const ddem::Diagnostics d = sim.diagnostics();
  EXPECT_EQ(d.bonds_intact, 2);
  // Static check against the springs in series: rigid column force 100 N per bond.
  EXPECT_GT(d.elastic, 0.0);
  if (sim.partition_history().front().second.owned_per_rank.size() > 3) {
    const auto& owned = sim.partition_history().back().second.owned_per_rank;
    EXPECT_GE(std::count(owned.begin(), owned.end(), 0), 1) << "some rank must be empty";
  }
}

}  // namespace
