// The set-up holds O(N / P) particles per rank (issue 12): at every point of the set-up
// (Simulation::setup_trace: the block of ids, the curve cells, their ghosts, the cell-graph
// partition, the final ghosts) a rank's store holds its owned particles plus ghosts and never
// the whole specimen, for a lattice, an HDF5 and a CSV particle file and a restart from a
// slice-read checkpoint. Three particles on up to four ranks (ranks that get no particle from
// a file or a checkpoint) give the one-rank bits.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>
#include <string>
#include <vector>

#include "ddem/io/checkpoint.hpp"
#include "ddem/io/scenario.hpp"
#include "ddem/solver/simulation.hpp"
#include "ddem/specimen/specimen.hpp"
#include "mpi_support.hpp"
#include "test_paths.hpp"
#include "test_scenarios.hpp"

namespace ddem {
namespace {

using test::rank_of;
using test::size_of;

// The lattice scenario's text with its specimen replaced by the particle file `path`.
std::string with_file(std::string yaml, const std::string& path) {
  const auto begin = yaml.find("  lattice:"), end = yaml.find("material:");
  return yaml.replace(begin, end - begin, "  file: " + path + "\n");
}

// Every stage: stored = owned + ghosts of the halo at that point, and less than the whole
// specimen; owned at most twice the even share (the partition's imbalance is far lower).
void expect_bounded(const Simulation& sim, const char* what) {
  SCOPED_TRACE(what);
  const std::size_t n = static_cast<std::size_t>(sim.global_particle_count());
  const std::size_t p = static_cast<std::size_t>(size_of(sim.comm()));
  ASSERT_GE(sim.setup_trace().size(), p > 1 ? 5u : 2u);
  for (const Simulation::SetupStage& s : sim.setup_trace()) {
    SCOPED_TRACE(s.stage);
    EXPECT_LE(s.owned, 2 * ((n + p - 1) / p));
    EXPECT_GE(s.stored, s.owned);
    if (p >= 2) {
      EXPECT_LT(s.stored, n) << "a rank holds as many particles as the whole specimen";
    }
  }
  // The last stage is the running state: stored is exactly owned + ghosts.
  const ParticleStore& ps = sim.particles();
  EXPECT_EQ(sim.setup_trace().back().stored, ps.n_owned + ps.n_ghost());
}

TEST(SetupMemory, NoStageHoldsTheWholeSpecimen) {
  test::BondedLattice o;
  o.counts = {12, 12, 12};
  const std::string yaml = test::bonded_lattice_yaml(o);
  const Scenario sc = parse_scenario_text(yaml, "lattice.yaml", {"time.end=1"});
  const std::string dir = test::scratch_dir("setup_memory");
  MPI_Barrier(MPI_COMM_WORLD);
  if (rank_of() == 0) {
    const SpecimenParticles s = build_specimen(sc.specimen);
    write_specimen_hdf5(dir + "/p.h5", s);
    write_particle_csv(dir + "/p.csv", s);
  }
  MPI_Barrier(MPI_COMM_WORLD);
  {
    Simulation sim(MPI_COMM_WORLD, sc);
    expect_bounded(sim, "lattice");
    for (int k = 0; k < 20; ++k) sim.step();
    write_checkpoint(MPI_COMM_WORLD, dir + "/ck.h5", sim.checkpoint_state());
  }
  for (const char* file : {"p.h5", "p.csv"}) {
    const Scenario from_file =
        parse_scenario_text(with_file(yaml, dir + "/" + file), file, {"time.end=1"});
    const Simulation sim(MPI_COMM_WORLD, from_file);
    expect_bounded(sim, file);
  }
  const CheckpointData ck = read_checkpoint_slice(MPI_COMM_WORLD, dir + "/ck.h5");
  const std::size_t p = static_cast<std::size_t>(size_of());
  EXPECT_LE(ck.particles.size(), (12 * 12 * 12 + p - 1) / p);
  const Simulation sim(MPI_COMM_WORLD, sc, ck);
  expect_bounded(sim, "restart");
  MPI_Barrier(MPI_COMM_WORLD);
}

struct State {
  std::int64_t gid;
  Vec3 x, v;
};

std::vector<State> by_id(const Simulation& sim) {
  const ParticleStore& p = sim.particles();
  std::vector<State> mine;
  for (std::size_t i = 0; i < p.n_owned; ++i) mine.push_back({p.gid[i], p.x[i], p.v[i]});
  std::vector<State> all = test::gather_on_root(mine, sim.comm());
  std::sort(all.begin(), all.end(), [](const State& l, const State& r) { return l.gid < r.gid; });
  return all;
}

bool same_bits(const std::vector<State>& a, const std::vector<State>& b) {
  return a.size() == b.size() &&
         (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(State)) == 0);
}

TEST(SetupMemory, RanksWithoutParticlesFromAFileOrACheckpoint) {
  test::BondedLattice o;
  o.counts = {3, 1, 1};
  const std::string yaml = test::bonded_lattice_yaml(o);
  const std::vector<std::string> set = {"time.end=1", "partition.every=7"};
  const Scenario sc = parse_scenario_text(yaml, "tiny.yaml", set);
  const std::string dir = test::scratch_dir("setup_memory_tiny");
  MPI_Barrier(MPI_COMM_WORLD);
  if (rank_of() == 0) write_particle_csv(dir + "/tiny.csv", build_specimen(sc.specimen));
  MPI_Barrier(MPI_COMM_WORLD);
  const auto run = [&](MPI_Comm comm, const Scenario& s, const CheckpointData* ck, int to) {
    Simulation sim = ck ? Simulation(comm, s, *ck) : Simulation(comm, s);
    while (sim.step_count() < to) sim.step();
    EXPECT_FALSE(sim.unstable()) << sim.instability_message();
    if (to == 10) write_checkpoint(comm, dir + "/tiny.h5", sim.checkpoint_state());
    return by_id(sim);
  };
  const auto one = run(MPI_COMM_SELF, sc, nullptr, 30);
  const Scenario from_file = parse_scenario_text(with_file(yaml, dir + "/tiny.csv"), "f", set);
  const auto file = run(MPI_COMM_WORLD, from_file, nullptr, 30);
  run(MPI_COMM_WORLD, sc, nullptr, 10);
  const CheckpointData ck = read_checkpoint_slice(MPI_COMM_WORLD, dir + "/tiny.h5");
  const auto restarted = run(MPI_COMM_WORLD, sc, &ck, 30);
  if (rank_of() == 0) {
    EXPECT_EQ(one.size(), 3u);
    EXPECT_TRUE(same_bits(file, one)) << "from the CSV file";
    EXPECT_TRUE(same_bits(restarted, one)) << "restarted from slices";
  }
  MPI_Barrier(MPI_COMM_WORLD);
}

}  // namespace
}  // namespace ddem
