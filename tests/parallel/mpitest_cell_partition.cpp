// The set-up's partition without a particle graph (parallel/cell_partition.hpp, issue 12): a
// specimen with fewer particles than ranks leaves ranks empty and still gives the one-rank bits;
// a lattice is spread over every rank, balanced, each particle on exactly one rank; the edge cut
// that METIS reports is the number of candidate pairs whose ends the ranks split.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>
#include <numeric>
#include <vector>

#include "ddem/io/scenario.hpp"
#include "ddem/parallel/cell_partition.hpp"
#include "ddem/parallel/collective.hpp"
#include "ddem/solver/simulation.hpp"
#include "mpi_support.hpp"
#include "test_scenarios.hpp"

namespace ddem {
namespace {

using test::gather_on_root;
using test::rank_of;
using test::size_of;

struct State {
  std::int64_t gid;
  Vec3 x, v;
};

std::vector<State> owned_state(const Simulation& sim) {
  const ParticleStore& p = sim.particles();
  std::vector<State> out;
  for (std::size_t i = 0; i < p.n_owned; ++i) out.push_back({p.gid[i], p.x[i], p.v[i]});
  return out;
}

std::vector<State> by_id(std::vector<State> s) {
  std::sort(s.begin(), s.end(), [](const State& l, const State& r) { return l.gid < r.gid; });
  return s;
}

bool same_bits(const std::vector<State>& a, const std::vector<State>& b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i)
    if (a[i].gid != b[i].gid || std::memcmp(&a[i].x, &b[i].x, sizeof(Vec3)) != 0 ||
        std::memcmp(&a[i].v, &b[i].v, sizeof(Vec3)) != 0)
      return false;
  return true;
}

std::vector<State> run(MPI_Comm comm, const Scenario& sc, int steps) {
  Simulation sim(comm, sc);
  for (int s = 0; s < steps; ++s) sim.step();
  EXPECT_FALSE(sim.unstable()) << sim.instability_message();
  return by_id(gather_on_root(owned_state(sim), comm));
}

// Three particles on up to four ranks: some ranks own nothing, at set-up and after.
TEST(CellPartition, RanksWithoutParticlesGiveTheOneRankBits) {
  test::BondedLattice o;
  o.counts = {3, 1, 1};
  const Scenario sc = parse_scenario_text(test::bonded_lattice_yaml(o), "tiny.yaml",
                                          {"time.end=1", "partition.every=7"});
  const auto all = run(MPI_COMM_WORLD, sc, 30);
  const auto one = run(MPI_COMM_SELF, sc, 30);
  if (rank_of() == 0) {
    ASSERT_EQ(all.size(), 3u);
    EXPECT_TRUE(same_bits(all, one));
  }
}

// A lattice large enough for the cell graph: every rank owns particles, the work is balanced,
// the ids are a partition of 0..N-1, and the reported edge cut counts the split pairs.
TEST(CellPartition, LatticeSpreadBalancedAndCutCounted) {
  test::BondedLattice o;
  o.counts = {24, 20, 18};
  const Scenario sc =
      parse_scenario_text(test::bonded_lattice_yaml(o), "lattice.yaml", {"time.end=1"});
  Simulation sim(MPI_COMM_WORLD, sc);
  const ParticleStore& p = sim.particles();
  const int size = size_of();
  EXPECT_GT(p.n_owned, 0u);
  std::vector<std::int64_t> ids(p.gid.begin(), p.gid.begin() + static_cast<long>(p.n_owned));
  const auto all = gather_on_root(ids, MPI_COMM_WORLD);
  const PartitionReport& report = sim.partition_report();
  // Pairs with an owned end whose other end is a ghost: each split pair is seen from both
  // sides, so half their sum over the ranks is the number of split pairs.
  const ContactStore& c = sim.contacts();
  long long split = 0;
  for (std::size_t k = 0; k < c.size(); ++k)
    if ((c.a[k] < p.n_owned) != (c.b[k] < p.n_owned)) ++split;
  long long split_all = 0;
  MPI_Allreduce(&split, &split_all, 1, MPI_LONG_LONG, MPI_SUM, MPI_COMM_WORLD);
  if (rank_of() != 0) return;
  std::vector<std::int64_t> sorted = all;
  std::sort(sorted.begin(), sorted.end());
  std::vector<std::int64_t> expected(24 * 20 * 18);
  std::iota(expected.begin(), expected.end(), 0);
  EXPECT_EQ(sorted, expected);
  if (size == 1) {
    EXPECT_EQ(report.edge_cut, 0);
    return;
  }
  EXPECT_LT(report.imbalance, 1.10);
  // The set-up graph is built from the candidate pairs at t = 0, the contacts from the same
  // pairs plus the bonds: the same set here (a bonded lattice inside the search distance).
  EXPECT_EQ(report.edge_cut, split_all / 2);
}

}  // namespace
}  // namespace ddem

namespace ddem {
namespace {

// smooth_parts on unit lattices with a boundary that a cell partition would leave: each run
// starts from a labelling, smooths it on the ranks of `comm` and returns every particle's part
// (on rank 0, by gid), the pairs cut and the ghosts needed (particles with a partner in
// another part, counted once per such part) before and after.
struct Labelled {
  std::int64_t gid;
  std::int64_t part;
  bool operator==(const Labelled&) const = default;
};

struct Smoothed {
  std::vector<Labelled> parts;
  std::int64_t cut_before = 0, cut_after = 0, ghosts_before = 0, ghosts_after = 0;
};

template <class Label>
Smoothed smoothed_parts(MPI_Comm comm, int nx, int ny, int nz, Label label) {
  const int rank = rank_of(comm), size = size_of(comm);
  const std::int64_t n = std::int64_t{nx} * ny * nz;
  ParticleStore p;
  for (std::int64_t id = n * rank / size; id < n * (rank + 1) / size; ++id)
    p.push_back(id, Vec3{double(id / (ny * nz)), double(id / nz % ny), double(id % nz)}, 0.5,
                1000.0);
  p.n_owned = p.size();
  Halo halo(comm);
  halo.build(p, 1.5);
  std::vector<CandidatePair> pairs;
  for (std::uint32_t i = 0; i < p.size(); ++i)
    for (std::uint32_t j = i + 1; j < p.size(); ++j)
      if ((i < p.n_owned || j < p.n_owned) && norm2(p.x[j] - p.x[i]) < 1.01)
        pairs.push_back({i, j});
  std::vector<double> part(p.size());
  for (std::size_t i = 0; i < p.size(); ++i)
    part[i] = label(int(p.x[i].x), int(p.x[i].y), int(p.x[i].z));
  const auto cut = [&] {
    std::int64_t c = 0;
    for (const CandidatePair& q : pairs) {  // once: by the owner of the lower gid
      const std::uint32_t low = p.gid[q.a] < p.gid[q.b] ? q.a : q.b;
      if (low < p.n_owned && part[q.a] != part[q.b]) ++c;
    }
    global_sum_in_place(comm, &c, 1);
    return c;
  };
  const auto ghosts = [&] {  // two parts: an owned particle with a partner across is one ghost
    std::vector<char> across(p.n_owned, 0);
    for (const CandidatePair& q : pairs)
      if (part[q.a] != part[q.b]) {
        if (q.a < p.n_owned) across[q.a] = 1;
        if (q.b < p.n_owned) across[q.b] = 1;
      }
    std::int64_t g = std::count(across.begin(), across.end(), 1);
    global_sum_in_place(comm, &g, 1);
    return g;
  };
  Smoothed out;
  out.cut_before = cut();
  out.ghosts_before = ghosts();
  smooth_parts(comm, p, pairs, 2, halo, part);
  out.cut_after = cut();
  out.ghosts_after = ghosts();
  std::vector<Labelled> mine;
  for (std::size_t i = 0; i < p.n_owned; ++i) mine.push_back({p.gid[i], std::int64_t(part[i])});
  out.parts = gather_on_root(mine, comm);
  std::sort(out.parts.begin(), out.parts.end(),
            [](const Labelled& l, const Labelled& r) { return l.gid < r.gid; });
  return out;
}

std::int64_t count_in_part_zero(const std::vector<Labelled>& parts) {
  return std::count_if(parts.begin(), parts.end(), [](const Labelled& l) { return l.part == 0; });
}

// A 20 x 4 x 4 lattice cut at x = 9.5, made jagged: the layer x = 9 sends its particles with
// y + z even to part 1, the layer x = 10 those with y + z odd to part 0. Smoothing puts the
// plane back (64 cut pairs to 16) with the sizes kept, and gives the same parts whichever
// ranks compute it, one or all.
TEST(CellPartition, SmoothingPutsAJaggedBoundaryBackOnAnyRankCount) {
  const auto jagged = [](int x, int y, int z) {
    const int parity = (y + z) % 2;
    return x < 10 ? (x == 9 && parity == 0 ? 1 : 0) : (x == 10 && parity == 1 ? 0 : 1);
  };
  const Smoothed all = smoothed_parts(MPI_COMM_WORLD, 20, 4, 4, jagged);
  const Smoothed one = smoothed_parts(MPI_COMM_SELF, 20, 4, 4, jagged);
  if (rank_of() != 0) return;
  EXPECT_EQ(all.cut_before, one.cut_before);
  EXPECT_EQ(all.cut_before, 16 + 4 * 8 + 16);  // the jagged cut: 64 pairs
  EXPECT_EQ(all.cut_after, 16);                // back to the plane x = 9.5
  EXPECT_EQ(all.parts, one.parts);
  EXPECT_EQ(count_in_part_zero(all.parts), 160);
}

// The boundary a cell partition leaves: a staircase. On a 24 x 8 x 8 lattice, part 0 holds
// x < 10 where y < 4 and x < 14 where y >= 4 (half the particles), so the boundary has a step
// 4 layers deep: 96 cut pairs and 176 ghosts against 64 and 128 for the plane x = 11.5 that
// splits it evenly. No single particle has more partners across than at home here (which is
// why moving particles one at a time by majority does not flatten it); the diffusion must
// flatten it: fewer cut pairs and ghosts, the two parts within 3% of each other's work, and
// the same parts on any rank count.
TEST(CellPartition, SmoothingFlattensAStaircaseOnAnyRankCount) {
  const auto staircase = [](int x, int y, int) { return x < (y < 4 ? 10 : 14) ? 0 : 1; };
  const Smoothed all = smoothed_parts(MPI_COMM_WORLD, 24, 8, 8, staircase);
  const Smoothed one = smoothed_parts(MPI_COMM_SELF, 24, 8, 8, staircase);
  if (rank_of() != 0) return;
  EXPECT_EQ(all.cut_before, 96);
  EXPECT_EQ(all.ghosts_before, 176);
  EXPECT_LT(all.cut_after, all.cut_before);
  EXPECT_LT(all.ghosts_after, all.ghosts_before);
  EXPECT_LE(all.ghosts_after, 128 * 110 / 100) << "within 10% of the flat boundary's";
  EXPECT_EQ(all.parts, one.parts);
  EXPECT_EQ(all.cut_after, one.cut_after);
  const std::int64_t zero = count_in_part_zero(all.parts);
  EXPECT_NEAR(double(zero) / double(24 * 8 * 8 - zero), 1.0, 0.03);
}

}  // namespace
}  // namespace ddem
