#pragma once
// Neighbor search (infrastructure, no physics): cell lists producing a Verlet candidate list
// with a skin, and the test that decides when it must be rebuilt.
#include <cstddef>
#include <cstdint>
#include <utility>
#include <vector>

#include "ddem/core/candidate_pair.hpp"
#include "ddem/core/particles.hpp"

namespace ddem {

/// Search distance of a pair: (rho_a + rho_b) (1 + strain_margin) + skin. A contact can only
/// form between particles closer than (rho_a + rho_b)(1 + max |n.eps.n|), so the list stays
/// complete while no particle moved more than skin/2 and no strain exceeds strain_margin.
inline double search_distance(double rho_a, double rho_b, double strain_margin, double skin) {
  return (rho_a + rho_b) * (1.0 + strain_margin) + skin;
}

/// All pairs (at least one owned) closer than search_distance, sorted by (gid[a], gid[b]).
/// Cell lists with cells no smaller than the largest search distance: O(N).
/// The list holds at most `max_pairs` pairs: when one more would be added, the search stops and
/// `*overflow` (if given) is set, so that memory stays bounded whatever the positions and radii
/// (the caller reports it, collectively).
std::vector<CandidatePair> find_candidate_pairs(const ParticleStore& p, double strain_margin,
                                                double skin, std::size_t max_pairs = SIZE_MAX,
                                                bool* overflow = nullptr);

/// Reference O(N^2) implementation, for tests.
std::vector<CandidatePair> find_candidate_pairs_brute_force(const ParticleStore& p,
                                                            double strain_margin, double skin);

/// Remembers where the particles were at the last build; tells when the list is stale.
class VerletTracker {
 public:
  /// Records the build state. `strain_margin` is the margin the list was built with;
  /// `strains_change` false (rigid particles: every strain stays zero) leaves the strains out of
  /// the per-step test.
  void record(const ParticleStore& p, double skin, double strain_margin,
              bool strains_change = true);
  /// True when an owned particle moved more than skin/2 or its strain exceeds the margin
  /// (local answer: the caller combines it over ranks).
  bool stale(const ParticleStore& p) const;
  /// stale() for a caller that measured the moves as it made them (the time loop's drift):
  /// `max_move2` is the largest |x - x_build|^2 of an owned particle.
  bool stale_after(double max_move2, const ParticleStore& p) const;
  /// Where the first `n_owned` particles were at the build; null if the build had fewer
  /// particles (the list is then stale).
  const Vec3* build_positions(std::size_t n_owned) const {
    return x_build_.size() < n_owned ? nullptr : x_build_.data();
  }
  double strain_margin() const { return strain_margin_; }
  /// Bytes it holds per owned particle (for the benchmark).
  static constexpr std::size_t bytes_per_particle() { return sizeof(Vec3); }

 private:
  std::vector<Vec3> x_build_;
  double half_skin2_ = 0;
  double strain_margin_ = 0;
  double strain_margin2_ = 0;  // its square: the per-step test needs no square root
  bool strains_change_ = true;
};

}  // namespace ddem
