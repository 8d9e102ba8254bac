// Contact store (include/ddem/core/contacts.hpp): history kept across rebuilds by gid key, intact
// bonds surviving outside the candidate list, the lost-bond error, the per-particle adjacency
// against an independent computation, and initial bond creation by the gap rule.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <map>
#include <numeric>
#include <random>
#include <stdexcept>
#include <utility>
#include <vector>

#include "ddem/core/contacts.hpp"
#include "ddem/neighbor/neighbor.hpp"

namespace ddem {
namespace {

using Key = std::pair<std::int64_t, std::int64_t>;

// Row of particles along x at the given positions, gids as given, all owned unless stated.
ParticleStore row(const std::vector<double>& xs, const std::vector<std::int64_t>& gids,
                  double rho = 1e-3) {
  ParticleStore p;
  for (std::size_t i = 0; i < xs.size(); ++i) p.push_back(gids[i], {xs[i], 0, 0}, rho, 2500.0);
  p.n_owned = p.size();
  return p;
}

// Candidate pair (canonical) from two local indices.
CandidatePair cp(const ParticleStore& p, std::uint32_t i, std::uint32_t j) {
  return p.gid[i] < p.gid[j] ? CandidatePair{i, j} : CandidatePair{j, i};
}

std::vector<CandidatePair> sorted_pairs(const ParticleStore& p, std::vector<CandidatePair> v) {
  std::sort(v.begin(), v.end(), [&](const CandidatePair& l, const CandidatePair& r) {
    return std::make_pair(p.gid[l.a], p.gid[l.b]) < std::make_pair(p.gid[r.a], p.gid[r.b]);
  });
  return v;
}

std::map<Key, std::size_t> index_by_key(const ContactStore& c, const ParticleStore& p) {
  std::map<Key, std::size_t> m;
  for (std::size_t k = 0; k < c.size(); ++k) m[{p.gid[c.a[k]], p.gid[c.b[k]]}] = k;
  return m;
}

// Topology invariants: sizes, gids consistent with local indices, canonical, sorted, unique.
void check_topology(const ContactStore& c, const ParticleStore& p) {
  ASSERT_EQ(c.b.size(), c.size());
  ASSERT_EQ(c.state.size(), c.size());
  ASSERT_EQ(c.d0.size(), c.size());
  ASSERT_EQ(c.f_te.size(), c.size());
  for (std::size_t k = 0; k < c.size(); ++k) {
    ASSERT_LT(c.a[k], p.size());
    ASSERT_LT(c.b[k], p.size());
    EXPECT_LT(p.gid[c.a[k]], p.gid[c.b[k]]);
    if (k > 0) {
      EXPECT_LT(Key(p.gid[c.a[k - 1]], p.gid[c.b[k - 1]]), Key(p.gid[c.a[k]], p.gid[c.b[k]]));
    }
  }
}

// Independent adjacency: for each owned particle, the contacts touching it sorted by partner gid.
void check_adjacency(const ContactStore& c, const ParticleStore& p) {
  const ContactAdjacency adj(p, c);
  ASSERT_EQ(adj.offset.size(), p.n_owned + 1);
  EXPECT_EQ(adj.offset[0], 0u);
  ASSERT_EQ(adj.contact.size(), adj.offset.back());
  ASSERT_EQ(adj.is_a.size(), adj.offset.back());
  const std::vector<std::uint32_t> counts = c.owned_pair_counts(p);
  for (std::size_t i = 0; i < p.n_owned; ++i) {
    std::vector<std::pair<std::int64_t, std::pair<std::uint32_t, std::uint8_t>>> mine;
    for (std::size_t k = 0; k < c.size(); ++k) {
      if (c.a[k] == i) mine.push_back({p.gid[c.b[k]], {static_cast<std::uint32_t>(k), 1}});
      if (c.b[k] == i) mine.push_back({p.gid[c.a[k]], {static_cast<std::uint32_t>(k), 0}});
    }
    std::sort(mine.begin(), mine.end());
    ASSERT_EQ(adj.offset[i + 1] - adj.offset[i], mine.size()) << "particle " << i;
    ASSERT_EQ(counts[i], mine.size()) << "particle " << i;
    for (std::size_t r = 0; r < mine.size(); ++r) {
      const std::uint32_t at = adj.offset[i] + static_cast<std::uint32_t>(r);
      EXPECT_EQ(adj.contact[at], mine[r].second.first) << "particle " << i << " entry " << r;
      EXPECT_EQ(adj.is_a[at], mine[r].second.second) << "particle " << i << " entry " << r;
      const std::uint32_t k = mine[r].second.first;
      EXPECT_EQ(adj.partner(c, at), mine[r].second.second ? c.b[k] : c.a[k]);
    }
  }
}

// New pairs start as none / d0 = 0 / zero spring; history of pairs present before and after is
// kept by gid key; pairs that left the list (not intact bonds) are dropped.
TEST(ContactStoreRebuild, KeepsHistoryInitialisesNewPairs) {
  ParticleStore p = row({0, 2e-3, 4e-3, 6e-3, 8e-3}, {10, 4, 7, 1, 3});
  ContactStore c;
  c.rebuild(p, sorted_pairs(p, {cp(p, 0, 1), cp(p, 1, 2), cp(p, 2, 3)}));
  check_topology(c, p);
  ASSERT_EQ(c.size(), 3u);
  for (std::size_t k = 0; k < c.size(); ++k) {
    EXPECT_EQ(c.state[k], BondState::none);
    EXPECT_EQ(c.d0[k], 0.0);
    EXPECT_EQ(c.f_te[k], Vec3{});
  }
  // Give each pair some history.
  auto idx = index_by_key(c, p);
  const std::size_t k47 = idx.at({4, 7}), k14 = idx.at({1, 7}), k410 = idx.at({4, 10});
  c.state[k47] = BondState::broken;
  c.f_te[k47] = {0, 1.5, -2};
  c.state[k14] = BondState::none;
  c.f_te[k14] = {0, 0, 3};
  c.state[k410] = BondState::none;  // will leave the list
  c.f_te[k410] = {1, 1, 1};

  // New list: keeps (4,7), (1,7), adds (1,3), (3,7); drops (4,10).
  c.rebuild(p, sorted_pairs(p, {cp(p, 1, 2), cp(p, 2, 3), cp(p, 3, 4), cp(p, 2, 4)}), c.history(p));
  check_topology(c, p);
  ASSERT_EQ(c.size(), 4u);
  idx = index_by_key(c, p);
  EXPECT_EQ(idx.count({4, 10}), 0u);
  EXPECT_EQ(c.state[idx.at({4, 7})], BondState::broken);
  EXPECT_EQ(c.f_te[idx.at({4, 7})], (Vec3{0, 1.5, -2}));
  EXPECT_EQ(c.f_te[idx.at({1, 7})], (Vec3{0, 0, 3}));
  for (const Key& k : {Key{1, 3}, Key{3, 7}}) {
    EXPECT_EQ(c.state[idx.at(k)], BondState::none);
    EXPECT_EQ(c.d0[idx.at(k)], 0.0);
    EXPECT_EQ(c.f_te[idx.at(k)], Vec3{});
  }
  check_adjacency(c, p);
  // A pair dropped and re-added starts fresh (its history is gone).
  c.rebuild(p, sorted_pairs(p, {cp(p, 0, 1)}), c.history(p));
  EXPECT_EQ(c.f_te[index_by_key(c, p).at({4, 10})], Vec3{});
}

// Intact bonds survive a rebuild whose candidate list no longer contains them, with state, d0
// and spring, even after the particles were reordered locally (mapping by gid).
TEST(ContactStoreRebuild, IntactBondSurvivesOutsideCandidateList) {
  ParticleStore p = row({0, 2e-3, 4e-3}, {5, 2, 8});
  ContactStore c;
  c.rebuild(p, sorted_pairs(p, {cp(p, 0, 1), cp(p, 1, 2)}));
  auto idx = index_by_key(c, p);
  c.state[idx.at({2, 5})] = BondState::intact;
  c.d0[idx.at({2, 5})] = 2.01e-3;
  c.f_te[idx.at({2, 5})] = {0, 0.25, 0};
  c.state[idx.at({2, 8})] = BondState::broken;  // broken: may be dropped
  // Reorder the particles (local indices change) and stretch the bond beyond the search range.
  ParticleStore q = row({4e-3, 0, 50e-3}, {8, 5, 2});
  c.rebuild(q, {}, c.history(p));  // the records taken on the store before the reordering
  check_topology(c, q);
  ASSERT_EQ(c.size(), 1u);
  EXPECT_EQ(q.gid[c.a[0]], 2);
  EXPECT_EQ(q.gid[c.b[0]], 5);
  EXPECT_EQ(c.a[0], 2u);
  EXPECT_EQ(c.b[0], 1u);
  EXPECT_EQ(c.state[0], BondState::intact);
  EXPECT_EQ(c.d0[0], 2.01e-3);
  EXPECT_EQ(c.f_te[0], (Vec3{0, 0.25, 0}));
  check_adjacency(c, q);
  // Also when the bond is in the list: it appears once.
  c.rebuild(q, sorted_pairs(q, {cp(q, 1, 2), cp(q, 0, 1)}), c.history(q));
  check_topology(c, q);
  EXPECT_EQ(c.size(), 2u);
  EXPECT_EQ(c.state[index_by_key(c, q).at({2, 5})], BondState::intact);
}

// An intact bond whose partner particle is no longer present: std::runtime_error (header).
TEST(ContactStoreRebuild, LostBondPartnerThrows) {
  ParticleStore p = row({0, 2e-3, 4e-3}, {0, 1, 2});
  ContactStore c;
  c.rebuild(p, {cp(p, 0, 1), cp(p, 1, 2)});
  c.state[1] = BondState::intact;  // bond 1-2
  ParticleStore q = row({0, 2e-3}, {0, 1});
  EXPECT_THROW(c.rebuild(q, {cp(q, 0, 1)}, c.history(p)), std::runtime_error);
}

// A bond between two ghosts is not kept on this rank (only pairs with an owned particle).
TEST(ContactStoreRebuild, GhostGhostBondNotKept) {
  ParticleStore p = row({0, 2e-3, 4e-3}, {0, 1, 2});
  ContactStore c;
  c.rebuild(p, {cp(p, 0, 1), cp(p, 1, 2)});
  c.state[1] = BondState::intact;  // bond 1-2
  p.n_owned = 1;                   // 1 and 2 become ghosts
  c.rebuild(p, {cp(p, 0, 1)}, c.history(p));
  ASSERT_EQ(c.size(), 1u);
  EXPECT_EQ(p.gid[c.b[0]], 1);
  check_adjacency(c, p);
}

// 300 spheres of radii 0.5-1.5 mm in a 12 mm cube, gids shuffled against the local order, the
// last 80 ghosts.
ParticleStore random_set(std::mt19937& gen) {
  std::uniform_real_distribution<double> ux(0.0, 12e-3), ur(0.5e-3, 1.5e-3);
  std::vector<std::int64_t> ids(300);
  std::iota(ids.begin(), ids.end(), 0);
  std::shuffle(ids.begin(), ids.end(), gen);
  ParticleStore p;
  for (int i = 0; i < 300; ++i) p.push_back(ids[i], {ux(gen), ux(gen), ux(gen)}, ur(gen), 2500.0);
  p.n_owned = 220;
  return p;
}

// Adjacency of a random set with ghosts and shuffled gids: each owned particle's contacts are in
// ascending partner gid order with the right adj_is_a (independent sort).
TEST(ContactStoreAdjacency, MatchesIndependentComputation) {
  std::mt19937 gen(2024);
  std::uniform_real_distribution<double> ux(0.0, 12e-3);
  ParticleStore p = random_set(gen);
  const auto pairs = find_candidate_pairs(p, 0.02, 0.2e-3);
  ASSERT_GT(pairs.size(), 500u);
  ContactStore c;
  c.rebuild(p, pairs);
  check_topology(c, p);
  EXPECT_EQ(c.size(), pairs.size());
  check_adjacency(c, p);
  // Make some intact bonds, move particles so that the list changes, rebuild, check again.
  for (std::size_t k = 0; k < c.size(); k += 7) c.state[k] = BondState::intact;
  for (auto& x : p.x) x += Vec3{ux(gen) * 0.05, -ux(gen) * 0.05, 0};
  c.rebuild(p, find_candidate_pairs(p, 0.02, 0.2e-3), c.history(p));
  check_topology(c, p);
  check_adjacency(c, p);
}

// The rebuild merges the candidates with the carried bonds: candidates given in any order make
// the same store (topology and histories) as the neighbor search's sorted list.
TEST(ContactStoreRebuild, CandidateOrderDoesNotMatter) {
  std::mt19937 gen(7);
  std::uniform_real_distribution<double> ux(0.0, 12e-3);
  ParticleStore p = random_set(gen);
  ContactStore sorted, shuffled;
  sorted.rebuild(p, find_candidate_pairs(p, 0.02, 0.2e-3));
  for (std::size_t k = 0; k < sorted.size(); k += 5) sorted.state[k] = BondState::intact;
  for (std::size_t k = 1; k < sorted.size(); k += 5) sorted.f_te[k] = {1e-3, 0, 0};
  shuffled = sorted;
  for (auto& x : p.x) x += Vec3{ux(gen) * 0.05, -ux(gen) * 0.05, 0};  // the list changes
  std::vector<CandidatePair> pairs = find_candidate_pairs(p, 0.02, 0.2e-3);
  const std::vector<ContactRecord> carried = sorted.history(p);
  sorted.rebuild(p, pairs, carried);
  std::shuffle(pairs.begin(), pairs.end(), gen);
  shuffled.rebuild(p, pairs, carried);
  check_topology(shuffled, p);
  EXPECT_EQ(shuffled.a, sorted.a);
  EXPECT_EQ(shuffled.b, sorted.b);
  EXPECT_EQ(shuffled.state, sorted.state);
  EXPECT_EQ(shuffled.d0, sorted.d0);
  EXPECT_EQ(shuffled.f_te, sorted.f_te);
  int bonds = 0;
  for (auto s : sorted.state) bonds += s == BondState::intact;
  EXPECT_GT(bonds, 50);
}

// create_bonds: gap <= tol (rho_a + rho_b)/2 bonds; d0 = current distance, or rho_a + rho_b with
// the touching reference; pairs farther than the tolerance stay unbonded.
TEST(ContactStoreCreateBonds, GapRuleAndReference) {
  const double ra = 1e-3, rb = 0.5e-3, tol = 1e-2;
  const double lim = tol * 0.5 * (ra + rb);  // 7.5e-6 m
  for (bool touching : {false, true}) {
    ParticleStore p;
    // Pairs (0,1) gap 0.99 lim, (2,3) gap 1.01 lim, (4,5) overlapping by 1e-5, (6,7) gap 0.
    const double gaps[] = {0.99 * lim, 1.01 * lim, -1e-5, 0.0};
    for (int k = 0; k < 4; ++k) {
      const double x0 = 10e-3 * k;
      p.push_back(2 * k, {x0, 0, 0}, ra, 2500.0);
      p.push_back(2 * k + 1, {x0 + ra + rb + gaps[k], 0, 0}, rb, 2500.0);
    }
    p.n_owned = p.size();
    ContactStore c;
    c.rebuild(p, find_candidate_pairs(p, 0.02, 0.2e-3));
    ASSERT_EQ(c.size(), 4u);
    c.f_te[0] = {1, 2, 3};
    c.create_bonds(p, tol, touching);
    for (int k = 0; k < 4; ++k) {
      SCOPED_TRACE("pair " + std::to_string(k) + (touching ? " touching" : " initial"));
      const double dist = norm(p.x[2 * k + 1] - p.x[2 * k]);
      if (k == 1) {
        EXPECT_EQ(c.state[k], BondState::none);
        continue;
      }
      EXPECT_EQ(c.state[k], BondState::intact);
      EXPECT_NEAR(c.d0[k], touching ? ra + rb : dist, 1e-15);
      EXPECT_EQ(c.f_te[k], Vec3{});
    }
    EXPECT_NEAR(c.d0[0], touching ? ra + rb : ra + rb + 0.99 * lim, 1e-15);
  }
}

}  // namespace
}  // namespace ddem
