#pragma once
// Internal (not installed): the frictionless soft-sphere relaxation of the packing generator
// (ddem/specimen/packing.hpp, steps 3-7), distributed over the ranks of a communicator on the
// solver's own infrastructure: the particles live in a ParticleStore (owned first, ghosts
// after), are spread along a space-filling curve of cells by migrate_particles (at a pair-list
// rebuild once one has moved a cutoff since the last spread), and see their neighbours on
// other ranks through a Halo rebuilt with every pair list.
//
// Why the result does not depend on the rank count (bit for bit):
//  - every pair is computed from its lower-gid end, so both ranks holding it get the same bits;
//  - a particle sums its pair forces in increasing partner gid, then adds the wall force;
//  - every sum over particles or pairs (FIRE's power and norms, the mean overlap) is an
//    ExactSum, every maximum an MPI_MAX: both independent of order and decomposition;
//  - the rebuild test, the FIRE state and every stopping test see only such global values;
//  - radius exchanges are chosen by a rule that depends on the gains and gids alone (see
//    exchange_radii), not on a sweep order.
#include <mpi.h>

#include <algorithm>
#include <cstdint>
#include <utility>
#include <vector>

#include "ddem/core/particles.hpp"
#include "ddem/io/scenario.hpp"
#include "ddem/parallel/halo.hpp"

namespace ddem::detail {

class PackingRelaxer {
 public:
  /// `owned`: this rank's particles (gid, x, radius; any share, ascending gid, no ghosts);
  /// `n_global` particles in all, `mean_radius` and `max_radius` over all of them (m), the same
  /// values on every rank.
  PackingRelaxer(MPI_Comm comm, const DomainSpec& domain, ParticleStore owned,
                 std::int64_t n_global, double mean_radius, double max_radius);

  /// Sets the radius scale s and restarts FIRE at rest.
  void set_scale(double s);
  double scale() const { return scale_; }
  double mean_radius() const { return mean_radius_; }
  std::int64_t n_global() const { return n_global_; }

  /// Short-range attraction of pairs with 0 < gap < range (rho_i + rho_j) s / 2 (0: none). The
  /// pair-list skin grows by the largest range so that every attracting pair stays listed.
  void set_attraction(double range);

  /// Radius exchanges at the current positions (packing.hpp, step 5). Returns their number.
  std::int64_t exchange_radii();

  /// Forces at the current positions (max_force, max_overlap, mean_overlap, on every rank).
  void compute_forces();
  /// One FIRE step (Bitzek et al. 2006) from the current forces (computed first if stale).
  void step();

  double max_force() const { return max_force_; }
  /// Largest pair overlap / smaller radius at the last force computation.
  double max_overlap() const { return max_overlap_; }
  /// Mean overlap of the overlapping pairs at the last force computation, m.
  double mean_overlap() const { return mean_overlap_; }
  /// Equilibrium to `relative` of the contact forces, or to `absolute` (m).
  bool balanced(double relative, double absolute) const {
    return max_force_ < std::max(relative * mean_overlap_, absolute);
  }

  /// Moves every sphere that protrudes through a wall back inside (along the wall normal).
  void project_inside();

  /// Collective: the largest and mean overlap / smaller radius over the overlapping pairs at
  /// the current positions and radii (radius scale 1).
  void measure_overlaps(double& largest, double& mean);

  /// This rank's owned particles (ghosts after them).
  const ParticleStore& particles() const { return p_; }
  /// The most particles (owned + ghosts) this rank has held at once.
  std::size_t peak_stored() const { return peak_stored_; }

 private:
  struct Pair {
    std::uint32_t a, b;  // local indices; gid[a] < gid[b]
  };
  struct Neighbour {
    std::int64_t gid;     // partner's gid: the order of every per-particle sum
    std::uint32_t pair;   // index into pairs_
    std::uint32_t local;  // partner's local index
  };

  struct ExchangeState {
    std::vector<double> exchanged;    // per local particle: 1 once its radius was exchanged
    std::vector<double> gain;         // per pair: the saving of exchanging (0: no candidate)
    std::vector<std::uint8_t> dirty;  // per local particle: its gains must be computed again
  };

  void rebuild(double range, bool ghost_pairs);
  void redistribute();
  /// Reorders the owned particles (no ghosts) by key(local index), ties by gid.
  template <class Key>
  void order_owned(Key key);
  void list_pairs(bool ghost_pairs);
  bool stale(double moved2) const;
  std::pair<double, double> local_forces();
  double cutoff() const { return 2.0 * scale_ * max_radius_ + skin_; }
  double exchange_energy(std::uint32_t a, double ra, std::uint32_t b, double rb) const;
  double exchange_gain(std::uint32_t a, std::uint32_t b) const;
  std::int64_t exchange_sweep(ExchangeState& state);

  MPI_Comm comm_;
  const DomainSpec& domain_;
  ParticleStore p_;
  Halo halo_;
  std::int64_t n_global_ = 0;
  std::size_t peak_stored_ = 0;
  double mean_radius_ = 0, max_radius_ = 0, skin_ = 0;
  double scale_ = 1, scale_built_ = 0, attraction_ = 0;
  bool built_ = false, forces_current_ = false, distributed_ = false;
  std::vector<Vec3> x_built_;  // owned positions at the last rebuild
  std::vector<Pair> pairs_;
  struct PairTerm {
    Vec3 on_b;       // force on the b end (on a: the negative)
    double overlap;  // m; 0: attracting, not overlapping; < 0: out of range, no term
  };
  std::vector<PairTerm> terms_;      // per pair, at the last force computation
  std::vector<double> overlap_sum_;  // per owned particle: overlaps of the pairs it heads, m
  std::vector<std::int32_t> overlap_count_;  // ... and their number
  std::vector<std::uint32_t> adjacent_;      // CSR start per listed particle into neighbours_
  std::vector<Neighbour> neighbours_;        // per particle, ascending partner gid
  // FIRE state (the same on every rank).
  double dt_ = 0, alpha_ = 0, power_ = 0, max_speed_ = 0;
  double speed2_if_positive_ = 0;  // sum |v + dt F|^2 over all particles, dt that of a
                                   // positive power
  double force2_ = 0;              // sum |F|^2 over all particles
  int positive_steps_ = 0;
  double max_force_ = 0, max_overlap_ = 0, mean_overlap_ = 0;
};

}  // namespace ddem::detail
