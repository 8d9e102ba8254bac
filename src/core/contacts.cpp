#include "ddem/core/contacts.hpp"

#include <algorithm>
#include <numeric>
#include <stdexcept>
#include <string>
#include <unordered_map>

namespace ddem {

std::vector<ContactRecord> ContactStore::history(const ParticleStore& p) const {
  std::vector<ContactRecord> out;
  for (std::size_t c = 0; c < size(); ++c)
    if (has_history(c)) out.push_back(record(p, c));
  return out;
}

namespace {

// A pair of the new topology: global ids (the key) and local indices.
struct PairKey {
  std::int64_t ga, gb;
  std::uint32_t a, b;
};

// Every history worth keeping, sorted by key, each key once: this rank's own plus what
// migration brought. A pair held on two ranks has the same history on both, so duplicates are
// interchangeable.
std::vector<ContactRecord> merged_histories(std::vector<ContactRecord> hist) {
  const auto key_less = [](const ContactRecord& l, const ContactRecord& r) {
    return l.gid_a != r.gid_a ? l.gid_a < r.gid_a : l.gid_b < r.gid_b;
  };
  std::stable_sort(hist.begin(), hist.end(), key_less);
  hist.erase(std::unique(hist.begin(), hist.end(),
                         [](const ContactRecord& l, const ContactRecord& r) {
                           return l.gid_a == r.gid_a && l.gid_b == r.gid_b;
                         }),
             hist.end());
  return hist;
}

// The new topology, sorted by key: the candidate pairs plus every intact bond with an owned
// end (bonds must survive even if they left the search distance).
std::vector<PairKey> topology_keys(const ParticleStore& p, const std::vector<CandidatePair>& pairs,
                                   const std::vector<ContactRecord>& hist) {
  std::vector<PairKey> keys;
  keys.reserve(pairs.size() + hist.size());
  for (const auto& pr : pairs) keys.push_back({p.gid[pr.a], p.gid[pr.b], pr.a, pr.b});
  std::unordered_map<std::int64_t, std::uint32_t> local;
  for (const auto& h : hist) {
    if (h.state != BondState::intact) continue;
    if (local.empty()) {
      local.reserve(p.size());
      for (std::size_t i = 0; i < p.size(); ++i)
        local.emplace(p.gid[i], static_cast<std::uint32_t>(i));
    }
    const auto ia = local.find(h.gid_a), ib = local.find(h.gid_b);
    const bool a_owned = ia != local.end() && ia->second < p.n_owned;
    const bool b_owned = ib != local.end() && ib->second < p.n_owned;
    if (!a_owned && !b_owned) continue;  // neither end lives here any more
    if (ia == local.end() || ib == local.end())
      throw std::runtime_error("contact rebuild: bond " + std::to_string(h.gid_a) + "-" +
                               std::to_string(h.gid_b) +
                               " lost its partner particle (stretched beyond the ghost layer)");
    keys.push_back({h.gid_a, h.gid_b, ia->second, ib->second});
  }
  // Two sorted runs: the candidates (the neighbor search sorts them canonically; a caller's
  // unsorted list is sorted here) and the bonds, in the histories' key order. A merge, not a
  // sort of the whole.
  const auto key_less = [](const PairKey& l, const PairKey& r) {
    return l.ga != r.ga ? l.ga < r.ga : l.gb < r.gb;
  };
  const auto bonds = keys.begin() + static_cast<std::ptrdiff_t>(pairs.size());
  if (!std::is_sorted(keys.begin(), bonds, key_less)) std::sort(keys.begin(), bonds, key_less);
  std::inplace_merge(keys.begin(), bonds, keys.end(), key_less);
  keys.erase(
      std::unique(keys.begin(), keys.end(),
                  [](const PairKey& l, const PairKey& r) { return l.ga == r.ga && l.gb == r.gb; }),
      keys.end());
  return keys;
}

}  // namespace

void ContactStore::rebuild(const ParticleStore& p, const std::vector<CandidatePair>& pairs,
                           std::vector<ContactRecord> carried) {
  const std::vector<ContactRecord> hist = merged_histories(std::move(carried));
  const std::vector<PairKey> keys = topology_keys(p, pairs, hist);

  // Merge the history (both lists sorted by key).
  const std::size_t n = keys.size();
  std::vector<BondState> new_state(n, BondState::none);
  std::vector<double> new_d0(n, 0.0);
  std::vector<Vec3> new_fte(n);
  std::size_t o = 0;
  for (std::size_t k = 0; k < n; ++k) {
    while (o < hist.size() && (hist[o].gid_a < keys[k].ga ||
                               (hist[o].gid_a == keys[k].ga && hist[o].gid_b < keys[k].gb)))
      ++o;
    if (o < hist.size() && hist[o].gid_a == keys[k].ga && hist[o].gid_b == keys[k].gb) {
      new_state[k] = hist[o].state;
      new_d0[k] = hist[o].d0;
      new_fte[k] = hist[o].f_te;
    }
  }
  a.resize(n);
  b.resize(n);
  for (std::size_t k = 0; k < n; ++k) {
    a[k] = keys[k].a;
    b[k] = keys[k].b;
  }
  state = std::move(new_state);
  d0 = std::move(new_d0);
  f_te = std::move(new_fte);
}

std::vector<std::uint32_t> ContactStore::owned_pair_counts(const ParticleStore& p) const {
  std::vector<std::uint32_t> count(p.n_owned, 0);
  for (std::size_t c = 0; c < size(); ++c) {
    if (a[c] < p.n_owned) ++count[a[c]];
    if (b[c] < p.n_owned) ++count[b[c]];
  }
  return count;
}

ContactAdjacency::ContactAdjacency(const ParticleStore& p, const ContactStore& c) {
  const std::size_t n_owned = p.n_owned;
  const std::vector<std::uint32_t> count = c.owned_pair_counts(p);
  offset.assign(n_owned + 1, 0);
  std::partial_sum(count.begin(), count.end(), offset.begin() + 1);
  contact.assign(offset.back(), 0);
  is_a.assign(offset.back(), 0);
  std::vector<std::uint32_t> fill(offset.begin(), offset.end() - 1);
  for (std::size_t k = 0; k < c.size(); ++k) {
    if (c.a[k] < n_owned) {
      contact[fill[c.a[k]]] = static_cast<std::uint32_t>(k);
      is_a[fill[c.a[k]]++] = 1;
    }
    if (c.b[k] < n_owned) {
      contact[fill[c.b[k]]] = static_cast<std::uint32_t>(k);
      is_a[fill[c.b[k]]++] = 0;
    }
  }
  // No sort needed: the list is ordered by (gid_a, gid_b), so a particle's contacts where it is
  // `b` come first, ordered by partner gid_a < its own gid, then those where it is `a`,
  // ordered by partner gid_b. Its adjacency is therefore already in partner-gid order.
}

void ContactStore::create_bonds(const ParticleStore& p, double gap_tolerance,
                                bool touching_reference) {
  for (std::size_t c = 0; c < size(); ++c) {
    const double ra = p.radius[a[c]], rb = p.radius[b[c]];
    const double dist = norm(p.x[b[c]] - p.x[a[c]]);
    const double gap = dist - ra - rb;
    if (gap <= gap_tolerance * 0.5 * (ra + rb)) {
      state[c] = BondState::intact;
      d0[c] = touching_reference ? ra + rb : dist;
      f_te[c] = {};
    }
  }
}

std::size_t ContactStore::bytes_per_contact() {
  return 2 * sizeof(std::uint32_t) + sizeof(BondState) + sizeof(double) + sizeof(Vec3);
}

}  // namespace ddem
