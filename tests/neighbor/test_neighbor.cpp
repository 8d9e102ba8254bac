// Neighbor search (include/ddem/neighbor/neighbor.hpp): the cell-list candidate list equals the
// O(N^2) reference and an independent pair criterion (search_distance), in canonical sorted order,
// with ghosts and shuffled ids; degenerate geometries; the Verlet staleness test.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <exception>
#include <numeric>
#include <random>
#include <set>
#include <utility>
#include <vector>

#include "ddem/neighbor/neighbor.hpp"

namespace ddem {
namespace {

constexpr double kMargin = 0.02;
constexpr double kSkin = 0.2e-3;

// n particles, radii in [0.5, 1.5] mm, centres uniform in a cube of side `box`; the first n_owned
// are owned; global ids a random permutation of 0..n-1 (fixed seed).
ParticleStore random_store(std::size_t n, std::size_t n_owned, double box, unsigned seed) {
  std::mt19937 gen(seed);
  std::uniform_real_distribution<double> ur(0.5e-3, 1.5e-3), ux(0.0, box);
  std::vector<std::int64_t> ids(n);
  std::iota(ids.begin(), ids.end(), 0);
  std::shuffle(ids.begin(), ids.end(), gen);
  ParticleStore p;
  for (std::size_t i = 0; i < n; ++i) {
    const double r = ur(gen);
    const Vec3 x{ux(gen), ux(gen), ux(gen)};
    p.push_back(ids[i], x, r, 2500.0);
  }
  p.n_owned = n_owned;
  return p;
}

// Independent criterion: at least one owned, distance < (rho_a + rho_b)(1 + margin) + skin,
// returned as (gid_low, gid_high) pairs in sorted order.
std::vector<std::pair<std::int64_t, std::int64_t>> expected_pairs(const ParticleStore& p) {
  std::vector<std::pair<std::int64_t, std::int64_t>> out;
  for (std::size_t i = 0; i < p.size(); ++i)
    for (std::size_t j = 0; j < p.size(); ++j) {
      if (i == j || (i >= p.n_owned && j >= p.n_owned)) continue;
      if (p.gid[i] >= p.gid[j]) continue;
      const double cut = (p.radius[i] + p.radius[j]) * (1 + kMargin) + kSkin;
      if (norm(p.x[j] - p.x[i]) < cut) out.emplace_back(p.gid[i], p.gid[j]);
    }
  std::sort(out.begin(), out.end());
  return out;
}

std::vector<std::pair<std::int64_t, std::int64_t>> as_gids(const ParticleStore& p,
                                                           const std::vector<CandidatePair>& v) {
  std::vector<std::pair<std::int64_t, std::int64_t>> out;
  for (const auto& c : v) out.emplace_back(p.gid[c.a], p.gid[c.b]);
  return out;
}

// Checks the structural properties and the equality with both references.
void check_store(const ParticleStore& p, const char* what) {
  SCOPED_TRACE(what);
  const auto cells = find_candidate_pairs(p, kMargin, kSkin);
  const auto brute = find_candidate_pairs_brute_force(p, kMargin, kSkin);
  EXPECT_EQ(cells, brute);  // same pairs, same order, same local indices
  EXPECT_EQ(as_gids(p, cells), expected_pairs(p));
  for (std::size_t k = 0; k < cells.size(); ++k) {
    const auto& c = cells[k];
    ASSERT_LT(c.a, p.size());
    ASSERT_LT(c.b, p.size());
    EXPECT_LT(p.gid[c.a], p.gid[c.b]);                   // canonical orientation
    EXPECT_FALSE(c.a >= p.n_owned && c.b >= p.n_owned);  // never ghost-ghost
    if (k > 0) {
      const auto& d = cells[k - 1];
      EXPECT_LT(std::make_pair(p.gid[d.a], p.gid[d.b]), std::make_pair(p.gid[c.a], p.gid[c.b]));
    }
  }
}

// search_distance is (rho_a + rho_b)(1 + margin) + skin (header formula).
TEST(SearchDistance, Formula) {
  EXPECT_DOUBLE_EQ(search_distance(1e-3, 0.5e-3, 0.02, 0.2e-3), 1.5e-3 * 1.02 + 0.2e-3);
}

// Random polydisperse sets with ghosts and shuffled ids: cell list == brute force == criterion.
TEST(FindCandidatePairs, RandomPolydisperseMatchesBruteForce) {
  struct Case {
    std::size_t n, n_owned;
    double box;
  };
  const Case cases[] = {{1, 1, 5e-3},        {2, 2, 3e-3},        {2, 1, 3e-3},
                        {2, 0, 3e-3},        {50, 50, 12e-3},     {50, 30, 12e-3},
                        {2000, 2000, 40e-3}, {2000, 1400, 40e-3}, {2000, 1000, 25e-3}};
  unsigned seed = 7;
  for (const auto& c : cases) {
    const ParticleStore p = random_store(c.n, c.n_owned, c.box, seed++);
    check_store(p, ("n=" + std::to_string(c.n) + " owned=" + std::to_string(c.n_owned)).c_str());
    if (c.n == 2000) {
      EXPECT_GT(find_candidate_pairs(p, kMargin, kSkin).size(), 1000u);
    }
  }
}

// Two ghosts alone: no pair, even if they overlap.
TEST(FindCandidatePairs, GhostGhostNeverListed) {
  ParticleStore p;
  p.push_back(0, {0, 0, 0}, 1e-3, 1.0);
  p.push_back(1, {1e-3, 0, 0}, 1e-3, 1.0);
  p.push_back(2, {1.5e-3, 0, 0}, 1e-3, 1.0);
  p.n_owned = 1;  // particle 0 owned; 1, 2 ghosts (overlapping each other)
  const auto pairs = find_candidate_pairs(p, kMargin, kSkin);
  ASSERT_EQ(pairs.size(), 2u);
  EXPECT_EQ(pairs[0], (CandidatePair{0, 1}));
  EXPECT_EQ(pairs[1], (CandidatePair{0, 2}));
}

// Canonical orientation follows gid, not the local index: local 0 with gid 9, local 1 with gid 3.
TEST(FindCandidatePairs, CanonicalOrientationByGid) {
  ParticleStore p;
  p.push_back(9, {0, 0, 0}, 1e-3, 1.0);
  p.push_back(3, {1.9e-3, 0, 0}, 1e-3, 1.0);
  p.n_owned = 2;
  const auto pairs = find_candidate_pairs(p, kMargin, kSkin);
  ASSERT_EQ(pairs.size(), 1u);
  EXPECT_EQ(pairs[0], (CandidatePair{1, 0}));
}

// Cut-off: a pair at distance just below the search distance is listed, just above is not.
TEST(FindCandidatePairs, CutoffBoundary) {
  const double cut = search_distance(1e-3, 0.7e-3, kMargin, kSkin);
  for (double f : {1 - 1e-9, 1 + 1e-9}) {
    ParticleStore p;
    p.push_back(0, {0, 0, 0}, 1e-3, 1.0);
    p.push_back(1, {0, f * cut, 0}, 0.7e-3, 1.0);
    p.n_owned = 2;
    EXPECT_EQ(find_candidate_pairs(p, kMargin, kSkin).size(), f < 1 ? 1u : 0u) << f;
  }
}

// Degenerate geometries: all centres on a line (zero extent in y, z) and on a plane, and a dense
// stack of coincident centres; the cell grid must still find exactly the brute-force pairs.
TEST(FindCandidatePairs, DegenerateLineAndPlane) {
  std::mt19937 gen(99);
  std::uniform_real_distribution<double> ur(0.5e-3, 1.5e-3), ux(0.0, 0.2);
  {
    ParticleStore p;
    for (int i = 0; i < 300; ++i) p.push_back(299 - i, {ux(gen), 0.0, 0.0}, ur(gen), 1.0);
    p.n_owned = 250;
    check_store(p, "line along x");
  }
  {
    ParticleStore p;
    std::uniform_real_distribution<double> u2(0.0, 30e-3);
    for (int i = 0; i < 800; ++i)
      p.push_back((i * 37) % 800, {u2(gen), -1.0, u2(gen)}, ur(gen), 1.0);
    p.n_owned = 700;
    check_store(p, "plane y = -1");
  }
  {
    ParticleStore p;  // regular touching line: each particle has its two neighbors
    for (int i = 0; i < 40; ++i) p.push_back(i, {0.0, 0.0, 2e-3 * i}, 1e-3, 1.0);
    p.n_owned = 40;
    check_store(p, "touching line along z");
    EXPECT_EQ(find_candidate_pairs(p, kMargin, kSkin).size(), 39u);
  }
  {
    ParticleStore p;
    for (int i = 0; i < 10; ++i) p.push_back(i, {1.0, 2.0, 3.0}, 1e-3, 1.0);
    p.n_owned = 10;
    check_store(p, "coincident centres");
    EXPECT_EQ(find_candidate_pairs(p, kMargin, kSkin).size(), 45u);
  }
}

// A particle flung far away (diverging run) must not break the search: the grid falls back to
// fewer cells (header comment); result still equals brute force.
TEST(FindCandidatePairs, FarOutlier) {
  for (double far : {10.0, 1e3}) {
    ParticleStore p = random_store(200, 200, 10e-3, 5);
    p.push_back(200, {far, far, far}, 1e-3, 1.0);
    p.n_owned = 201;
    check_store(p, ("outlier at " + std::to_string(far)).c_str());
  }
}

// Outlier far away along all three axes (10 km, a diverging run): the cell count
// (extent / cell)^3 ~ 3e19 exceeds the int64 range; the fallback to fewer cells must still give
// the brute-force list (no exception).
TEST(FindCandidatePairs, FarOutlierAllAxes) {
  ParticleStore p = random_store(200, 200, 10e-3, 5);
  p.push_back(200, {1e4, 1e4, 1e4}, 1e-3, 1.0);
  p.n_owned = 201;
  std::vector<CandidatePair> cells;
  try {
    cells = find_candidate_pairs(p, kMargin, kSkin);
  } catch (const std::exception& e) {
    ADD_FAILURE() << "find_candidate_pairs threw: " << e.what();
    return;
  }
  EXPECT_EQ(cells, find_candidate_pairs_brute_force(p, kMargin, kSkin));
}

// ---------------------------------------------------------------- VerletTracker

// Fresh record: not stale; a move of 0.49 skin keeps it fresh, 0.51 skin makes it stale
// (threshold skin/2); strain Frobenius norm above the margin makes it stale; only owned
// particles are looked at.
TEST(VerletTracker, StaleRules) {
  ParticleStore p = random_store(20, 15, 8e-3, 3);
  VerletTracker t;
  t.record(p, kSkin, kMargin);
  EXPECT_EQ(t.strain_margin(), kMargin);
  EXPECT_FALSE(t.stale(p));

  ParticleStore q = p;
  q.x[7] += Vec3{0.49 * kSkin, 0, 0};
  EXPECT_FALSE(t.stale(q));
  q.x[7] = p.x[7] + Vec3{0, 0, -0.51 * kSkin};
  EXPECT_TRUE(t.stale(q));
  // Diagonal move: norm counts, not components (0.3 skin per axis = 0.52 skin in norm).
  q.x[7] = p.x[7] + Vec3{0.3 * kSkin, 0.3 * kSkin, 0.3 * kSkin};
  EXPECT_TRUE(t.stale(q));
  // A ghost moving does not count here: its owner rank answers for it (the caller combines
  // the answers over ranks).
  q = p;
  q.x[18] += Vec3{0, 0.6 * kSkin, 0};
  EXPECT_FALSE(t.stale(q));

  // Strain: Frobenius sqrt(sum e_ij^2) compared with the margin.
  q = p;
  q.strain[3] = {0.9 * kMargin, 0, 0, 0, 0, 0};
  EXPECT_FALSE(t.stale(q));
  q.strain[3] = {0.9 * kMargin, -0.5 * kMargin, 0, 0, 0, 0};  // norm 1.03 margin
  EXPECT_TRUE(t.stale(q));
  q.strain[3] = {0, 0, 0, 0.75 * kMargin, 0, 0};  // shear counts twice: norm 1.06 margin
  EXPECT_TRUE(t.stale(q));
  q.strain[3] = {0, 0, 0, 0.7 * kMargin, 0, 0};  // 0.99 margin
  EXPECT_FALSE(t.stale(q));

  // More owned particles than recorded: stale.
  q = p;
  q.push_back(99, {0, 0, 0}, 1e-3, 1.0);
  q.n_owned = q.size();
  EXPECT_TRUE(t.stale(q));
}

// The time loop measures the moves in its drift and asks stale_after(): the same rules, the
// largest squared move given; a record for rigid particles (strains never change) leaves the
// strains out; build_positions() is null when the build had fewer particles.
TEST(VerletTracker, StaleAfterAMeasuredMove) {
  ParticleStore p = random_store(20, 15, 8e-3, 3);
  VerletTracker t;
  t.record(p, kSkin, kMargin);
  ASSERT_NE(t.build_positions(p.n_owned), nullptr);
  EXPECT_EQ(t.build_positions(p.n_owned)[4], p.x[4]);
  EXPECT_FALSE(t.stale_after(0.24 * kSkin * kSkin, p));
  EXPECT_TRUE(t.stale_after(0.26 * kSkin * kSkin, p));
  ParticleStore q = p;
  q.strain[3] = {0.9 * kMargin, -0.5 * kMargin, 0, 0, 0, 0};  // beyond the margin
  EXPECT_TRUE(t.stale_after(0.0, q));
  VerletTracker rigid;
  rigid.record(p, kSkin, 0.0, false);
  EXPECT_FALSE(rigid.stale_after(0.0, q));
  EXPECT_TRUE(rigid.stale_after(0.26 * kSkin * kSkin, q));
  q.push_back(99, {0, 0, 0}, 1e-3, 1.0);
  q.n_owned = q.size();
  EXPECT_EQ(t.build_positions(q.n_owned), nullptr);
  EXPECT_TRUE(t.stale_after(0.0, q));
}

}  // namespace
}  // namespace ddem
