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
#include "mpi_support.hpp"
#include "test_scenarios.hpp"

namespace {

// Everything a particle carries, as raw bits, by gid; collected on rank 0 of comm.
using State = std::map<std::int64_t, std::vector<std::uint64_t>>;
using History = std::map<std::pair<std::int64_t, std::int64_t>, std::vector<std::uint64_t>>;

std::uint64_t bits(double d) {
  std::uint64_t u;
  std::memcpy(&u, &d, sizeof u);
  return u;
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
  const auto all = ddem::test::gather_on_root(mine, comm);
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
  for (const auto& r : sim.contacts().history(sim.particles())) {
    // A broken bond without a loaded spring acts exactly like a pair that was never bonded; how
    // long such a record lingers depends on when the neighbor list was last rebuilt, which
    // migration changes. Everything else must match.
    if (r.state == ddem::BondState::broken && r.f_te == ddem::Vec3{}) continue;
    mine.insert(mine.end(),
                {static_cast<std::uint64_t>(r.gid_a), static_cast<std::uint64_t>(r.gid_b),
                 static_cast<std::uint64_t>(r.state), bits(r.d0), bits(r.f_te.x), bits(r.f_te.y),
                 bits(r.f_te.z)});
  }
  const auto all = ddem::test::gather_on_root(mine, comm);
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

// The shared bonded lattice (tests/support/test_scenarios.hpp), larger, one side pulled sideways
// as well, on a frictional floor.
Outcome run(MPI_Comm comm, int shuffle_every, int repartition_every) {
  std::vector<std::string> overrides;
  if (repartition_every > 0)
    overrides.push_back("partition.every=" + std::to_string(repartition_every));
  const ddem::Scenario sc = ddem::parse_scenario_text(
      ddem::test::bonded_lattice_yaml(
          {.counts = {6, 5, 8}, .pull = ddem::test::LatticePull::side, .floor = true}),
      "migration.yaml", overrides);
  ddem::Simulation sim(comm, sc);
  std::uint64_t seed = 2024;
  while (sim.time() < sc.time.end && !sim.unstable()) {
    sim.step();
    if (shuffle_every > 0 && sim.step_count() % shuffle_every == 0)
      sim.migrate(shuffled_owners(sim.global_particle_count(), ddem::test::size_of(comm), seed++));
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

TEST(Migration, RandomShufflesKeepEveryHistory) {
  const Outcome shuffled = run(MPI_COMM_WORLD, 7, 0);
  if (ddem::test::rank_of() != 0) return;
  const Outcome single = run(MPI_COMM_SELF, 0, 0);
  EXPECT_GT(single.broken, 0) << "the scenario is meant to break bonds";
  EXPECT_GT(single.history.size(), static_cast<std::size_t>(single.intact))
      << "the scenario is meant to have frictional or broken pairs with history too";
  expect_same(shuffled, single);
}

TEST(Migration, MetisRepartitioningEveryFewSteps) {
  const Outcome repartitioned = run(MPI_COMM_WORLD, 0, 9);
  if (ddem::test::size_of() > 1) {
    EXPECT_GT(repartitioned.partitions, 10u) << "partition.every must trigger";
  } else {
    EXPECT_EQ(repartitioned.partitions, 1u) << "one rank never repartitions";
  }
  if (ddem::test::rank_of() != 0) return;
  expect_same(repartitioned, run(MPI_COMM_SELF, 0, 0));
}

}  // namespace
