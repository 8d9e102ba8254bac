#pragma once
// Per-pair interaction storage with history, keyed by the two global ids in canonical order
// (lower id first). Holds every Verlet candidate pair of the rank plus every intact bond; a
// pair shared by two ranks (owned on one, ghost on the other) is stored and updated identically
// on both, so no force needs sending back.
#include <cstdint>
#include <vector>

#include "ddem/core/bond_state.hpp"
#include "ddem/core/candidate_pair.hpp"
#include "ddem/core/particles.hpp"
#include "ddem/core/vec3.hpp"

namespace ddem {

/// The history of one pair, as carried across rebuilds and migrations.
struct ContactRecord {
  std::int64_t gid_a = 0, gid_b = 0;  ///< gid_a < gid_b
  BondState state = BondState::none;
  double d0 = 0;  ///< bond reference distance, m
  Vec3 f_te;      ///< tangential spring force on a, N
};

/// One tangential wall spring (Simulation's per-wall, per-particle history).
struct WallSpringRecord {
  std::int32_t wall = 0;
  std::int64_t gid = 0;
  Vec3 spring;  ///< N
};

struct ContactStore {
  // Topology (rebuilt with the neighbor list), sorted by (gid[a], gid[b]). The global ids are
  // the particles' (ParticleStore::gid, [static], so also valid for ghosts), not stored twice.
  std::vector<std::uint32_t> a, b;  ///< local indices, gid[a] < gid[b]
  // History, carried across rebuilds by key.
  std::vector<BondState> state;
  std::vector<double> d0;  ///< bond reference distance, m
  std::vector<Vec3> f_te;  ///< tangential spring force on a, N (Eq. 13)
  // No per-step results: the contact pass sums them into the particles, and tallies or keeps
  // them only where asked (ContactPass's PairTally, PairResults).
  // No adjacency either: the pass needs none (ContactAdjacency, built where needed).

  std::size_t size() const { return a.size(); }

  /// Replaces the topology by `pairs` plus the intact bonds in `carried` that have an owned end,
  /// giving every new pair the history `carried` holds for it. `carried` is what survives: this
  /// store's history(), taken while the particle store still was the one its topology indexes
  /// (before the ghost layer is rebuilt or particles migrate), plus the histories that arrived
  /// with migrating particles; duplicates are interchangeable. Throws std::runtime_error if an
  /// intact bond with an owned end has lost its partner (a lost bond is a bug, never dropped).
  void rebuild(const ParticleStore& p, const std::vector<CandidatePair>& pairs,
               std::vector<ContactRecord> carried = {});

  /// Every pair with a non-trivial history (bonded, broken, or a loaded tangential spring).
  /// `p` is the particle store the topology was built on (ghosts included).
  std::vector<ContactRecord> history(const ParticleStore& p) const;
  /// True when pair k has a history worth keeping (bonded, broken, or a loaded spring).
  bool has_history(std::size_t k) const {
    return state[k] != BondState::none || !(f_te[k] == Vec3{});
  }
  /// The history of pair k as a record (`p` as for history()).
  ContactRecord record(const ParticleStore& p, std::size_t k) const {
    return {p.gid[a[k]], p.gid[b[k]], state[k], d0[k], f_te[k]};
  }

  /// Bonds every pair whose gap at the current positions is at most
  /// gap_tolerance * (rho_a + rho_b) / 2; reference distance = current distance, or
  /// rho_a + rho_b when `touching_reference`.
  void create_bonds(const ParticleStore& p, double gap_tolerance, bool touching_reference);

  /// Per owned particle, the number of its pairs.
  std::vector<std::uint32_t> owned_pair_counts(const ParticleStore& p) const;

  /// Bytes per stored contact (for the benchmark).
  static std::size_t bytes_per_contact();
};

/// Per owned particle, its pairs in order of partner gid (CSR): the pairs of particle i are
/// contact[offset[i] .. offset[i+1]), is_a[e] telling whether i is the pair's `a` side. Summing
/// in this order makes a particle's sum independent of the decomposition. Built where needed
/// (the converged scheme's Jacobian, migration) from the store and the particle store its
/// topology indexes, not kept by the store (10 B per pair): the contact pass needs none, the
/// store being sorted by (gid[a], gid[b]).
struct ContactAdjacency {
  std::vector<std::uint32_t> offset, contact;
  std::vector<std::uint8_t> is_a;
  ContactAdjacency() = default;
  ContactAdjacency(const ParticleStore& p, const ContactStore& c);
  /// The other end of entry e.
  std::uint32_t partner(const ContactStore& c, std::uint32_t e) const {
    return is_a[e] ? c.b[contact[e]] : c.a[contact[e]];
  }
};

}  // namespace ddem
