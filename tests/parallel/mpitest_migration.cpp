// Migration keeps every contact's history exactly: ownership is shuffled at random every few
// steps (Simulation::migrate) while bonds break and frictional contacts slide; at the end every
// particle's state and every pair's history (bond state, reference distance, tangential spring)
// equals, bit for bit, that of an undisturbed one-rank run, and no bond is lost or duplicated.
// The same holds for METIS repartitioning driven by the scenario (partition.every).
#include <gtest/gtest.h>
#include <mpi.h>

#include <cstdint>
#include <cstring>
#include <map>
#include <tuple>
#include <vector>

#include "ddem/solver/simulation.hpp"

namespace {

const char* kScenario = R"(
specimen:
  lattice: {type: simple_cubic, counts: [6, 5, 8], radius: 1.0e-3,
            jitter: 0.02, radius_variation: 0.05, seed: 7}
material: {density: 7800, kn: 1.0e8, kt_over_kn: 0.3, xi_n: 0.5, xi_t: 0.2, friction: 0.4,
           deformable: true, E_p: 2.0e11, nu_p: 0.3,
           bond: {normal_strength: 2.0e3, shear_strength: 1.5e3, gap_tolerance: 0.3}}
damping: {alpha_t: 0.05, alpha_r: 0.05}
sets:
  top: {layer: {axis: z, side: max}}
  bottom: {layer: {axis: z, side: min}}
  side: {box: {min: [0.004, -1.0, 0.0], max: [1.0, 1.0, 1.0]}}
constraints: [{set: bottom, fix: [x, y, z]}]
loads:
  - {set: top, direction: [0.3, 0.1, -1], curve: [[0, 0], [2.0e-5, 3.0e3]]}
  - {set: side, direction: [1, 0.2, 0], curve: [[0, 0], [2.0e-5, 800]]}
walls:
  - {name: floor, point: [0, 0, -1.0e-3], normal: [0, 0, 1], kn: 1.0e8, kt: 2.0e7, friction: 0.3}
time: {end: 3.0e-5}
)";

// Everything a particle carries, as raw bits, by gid; collected on rank 0 of comm.
using State = std::map<std::int64_t, std::vector<std::uint64_t>>;
using History = std::map<std::pair<std::int64_t, std::int64_t>, std::vector<std::uint64_t>>;

std::uint64_t bits(double d) {
  std::uint64_t u;
  std::memcpy(&u, &d, sizeof u);
  return u;
}

std::vector<std::uint64_t> gather(const std::vector<std::uint64_t>& mine, MPI_Comm comm) {
  int size = 1, rank = 0;
  MPI_Comm_size(comm, &size);
  MPI_Comm_rank(comm, &rank);
  int n = static_cast<int>(mine.size());
  std::vector<int> counts(size), displs(size, 0);
  MPI_Gather(&n, 1, MPI_INT, counts.data(), 1, MPI_INT, 0, comm);
  for (int r = 1; r < size; ++r) displs[r] = displs[r - 1] + counts[r - 1];
  std::vector<std::uint64_t> all(rank == 0 ? displs[size - 1] + counts[size - 1] : 0);
  MPI_Gatherv(mine.data(), n, MPI_UINT64_T, all.data(), counts.data(), displs.data(), MPI_UINT64_T,
              0, comm);
  return all;
}

State particle_state(const ddem::Simulation& sim, MPI_Comm comm) {
  const ddem::ParticleStore& p = sim.particles();
  std::vector<std::uint64_t> mine;
  for (std::size_t i = 0; i < p.n_owned; ++i) {
    const ddem::Sym3& e = p.strain[i];
    mine.push_back(static_cast<std::uint64_t>(p.gid[i]));
    for (double d : {p.x[i].x, p.x[i].y, p.x[i].z, p.v[i].x, p.v[i].y, p.v[i].z, p.w[i].x, p.w[i].y,
                     p.w[i].z, e.xx, e.yy, e.zz, e.xy, e.yz, e.xz})
      mine.push_back(bits(d));
    mine.push_back(static_cast<std::uint64_t>(p.n_broken[i]));
  }
  const auto all = gather(mine, comm);
  State out;
  for (std::size_t k = 0; k + 17 <= all.size(); k += 17)
    out[static_cast<std::int64_t>(all[k])] =
        std::vector<std::uint64_t>(all.begin() + k + 1, all.begin() + k + 17);
  return out;
}

// Histories of every pair that affects the dynamics; a pair held by two ranks must have the same
// history on both.
History contact_history(const ddem::Simulation& sim, MPI_Comm comm, bool* consistent) {
  std::vector<std::uint64_t> mine;
  for (const auto& r : sim.contacts().history()) {
    // A broken bond without a loaded spring acts exactly like a pair that was never bonded; how
    // long such a record lingers depends on when the neighbour list was last rebuilt, which
    // migration changes. Everything else must match.
    if (r.state == ddem::BondState::broken && r.f_te == ddem::Vec3{}) continue;
    mine.insert(mine.end(),
                {static_cast<std::uint64_t>(r.gid_a), static_cast<std::uint64_t>(r.gid_b),
                 static_cast<std::uint64_t>(r.state), bits(r.d0), bits(r.f_te.x), bits(r.f_te.y),
                 bits(r.f_te.z)});
  }
  const auto all = gather(mine, comm);
  History out;
  *consistent = true;
  for (std::size_t k = 0; k + 7 <= all.size(); k += 7) {
    const auto key =
        std::make_pair(static_cast<std::int64_t>(all[k]), static_cast<std::int64_t>(all[k + 1]));
    std::vector<std::uint64_t> h(all.begin() + k + 2, all.begin() + k + 7);
    const auto [it, fresh] = out.emplace(key, h);
    if (!fresh && it->second != h) *consistent = false;
  }
  return out;
}

// Deterministic pseudo-random owners, identical on every rank.
std::vector<int> shuffled_owners(std::int64_t n, int ranks, std::uint64_t seed) {
  std::vector<int> owner(static_cast<std::size_t>(n));
  for (auto& o : owner) {
    seed = seed * 6364136223846793005ULL + 1442695040888963407ULL;
    o = static_cast<int>((seed >> 33) % static_cast<std::uint64_t>(ranks));
  }
  return owner;
}

struct Outcome {
  State state;
  History history;
  bool consistent = true;
  std::int64_t intact = 0, broken = 0;
  std::size_t partitions = 0;
};

Outcome run(MPI_Comm comm, int shuffle_every, int repartition_every) {
  int size = 1;
  MPI_Comm_size(comm, &size);
  std::vector<std::string> overrides;
  if (repartition_every > 0)
    overrides.push_back("partition.every=" + std::to_string(repartition_every));
  const ddem::Scenario sc = ddem::parse_scenario_text(kScenario, "migration.yaml", overrides);
  ddem::Simulation sim(comm, sc);
  std::uint64_t seed = 2024;
  while (sim.time() < sc.time.end && !sim.unstable()) {
    sim.step();
    if (shuffle_every > 0 && sim.step_count() % shuffle_every == 0)
      sim.migrate(shuffled_owners(sim.global_particle_count(), size, seed++));
  }
  EXPECT_FALSE(sim.unstable()) << sim.instability_message();
  Outcome o;
  const ddem::Diagnostics d = sim.diagnostics();
  o.intact = d.bonds_intact;
  o.broken = d.bonds_broken;
  o.partitions = sim.partition_history().size();
  o.state = particle_state(sim, comm);
  o.history = contact_history(sim, comm, &o.consistent);
  return o;
}

void expect_same(const Outcome& got, const Outcome& want) {
  EXPECT_TRUE(got.consistent) << "a pair held by two ranks has two different histories";
  EXPECT_EQ(got.intact, want.intact) << "bonds lost or duplicated";
  EXPECT_EQ(got.broken, want.broken);
  ASSERT_EQ(got.state.size(), want.state.size());
  for (const auto& [gid, s] : want.state) {
    const auto it = got.state.find(gid);
    ASSERT_NE(it, got.state.end()) << "particle " << gid << " lost";
    ASSERT_EQ(it->second, s) << "particle " << gid << " differs";
  }
  ASSERT_EQ(got.history.size(), want.history.size()) << "contact histories lost or invented";
  for (const auto& [key, h] : want.history) {
    const auto it = got.history.find(key);
    ASSERT_NE(it, got.history.end()) << "pair " << key.first << "-" << key.second << " lost";
    ASSERT_EQ(it->second, h) << "pair " << key.first << "-" << key.second << " history differs";
  }
}

int world_rank() {
  int rank = 0;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  return rank;
}

TEST(Migration, RandomShufflesKeepEveryHistory) {
  const Outcome shuffled = run(MPI_COMM_WORLD, 7, 0);
  if (world_rank() != 0) return;
  const Outcome single = run(MPI_COMM_SELF, 0, 0);
  EXPECT_GT(single.broken, 0) << "the scenario is meant to break bonds";
  EXPECT_GT(single.history.size(), static_cast<std::size_t>(single.intact))
      << "the scenario is meant to have frictional or broken pairs with history too";
  expect_same(shuffled, single);
}

TEST(Migration, MetisRepartitioningEveryFewSteps) {
  int size = 1;
  MPI_Comm_size(MPI_COMM_WORLD, &size);
  const Outcome repartitioned = run(MPI_COMM_WORLD, 0, 9);
  if (size > 1) {
    EXPECT_GT(repartitioned.partitions, 10u) << "partition.every must trigger";
  } else {
    EXPECT_EQ(repartitioned.partitions, 1u) << "one rank never repartitions";
  }
  if (world_rank() != 0) return;
  expect_same(repartitioned, run(MPI_COMM_SELF, 0, 0));
}

}  // namespace
