#pragma once
// The particle-particle force pass (kernel layer): loops over the contact store and calls the
// contact laws (Eq. 8-21) with the deformed overlap (Eq. 29-31), and in the same loop sums each
// particle's resultants (Eq. 4, 5) and average stress (Eq. 22). Owns the per-contact scratch of
// the current step.
#include <cstdint>
#include <vector>

#include "ddem/core/contacts.hpp"
#include "ddem/core/particles.hpp"
#include "ddem/io/broken_bonds.hpp"
#include "ddem/io/scenario.hpp"
#include "ddem/laws/contact_laws.hpp"

namespace ddem {

/// Bond breakages found on this rank (each bond once, on the owner of its lower-id particle).
struct BondBreakLog {
  std::int64_t count = 0;          ///< since the start of the run (this rank's share)
  std::vector<BondBreak> pending;  ///< events not yet taken by the output
};

/// When a committed pass runs: the step it completes (for the failure records).
struct PassClock {
  double dt = 0;          ///< s
  std::int64_t step = 0;  ///< the step being computed (completed steps + 1)
  double time = 0;        ///< s, the end of that step
};

/// What a committed pass sums over its pairs when asked to (the diagnostics and the Eq. 42
/// average stress read it at output steps): the pairs whose `a` end this rank owns, so each pair
/// once over the ranks, in store order. Formed on request only, as LAMMPS forms energies and
/// virials: the sums cost about as much as a tenth of the pass.
struct PairTally {
  double elastic_energy = 0;  ///< J, in the active pairs' normal and tangential springs
  double active = 0;          ///< pairs transmitting force
  Sym3 branch_stress;         ///< sum of sym((x_b - x_a) (x) f_a) over the active pairs, N m
};

/// Per-pair results of one pass, where a caller asks for them (the converged scheme's
/// provisional pass, tests): kept for every pair they would cost 33 B per pair and three stores
/// per pair-step.
struct PairResults {
  std::vector<Vec3> force;           ///< contact force on a, N (b receives -force)
  std::vector<double> delta_c;       ///< deformed overlap, m
  std::vector<std::uint8_t> active;  ///< transmits force this step
  void resize(std::size_t n) {
    force.resize(n);
    delta_c.resize(n);
    active.resize(n);
  }
};

/// What a pass records beyond its sums, where asked (null: nothing).
struct PassRecords {
  PairTally* tally = nullptr;
  PairResults* results = nullptr;
  bool any() const { return tally || results; }
};

/// What a pass over the pairs is for: a trial evaluation of the converged scheme (the stress
/// only, frozen topology), the step's commit, or the provisional commit at the converged
/// scheme's initial guess (ContactPass::provisional()).
enum class PassMode { trial, commit, provisional };

class ContactPass {
 public:
  /// Material constants of the pair laws (one material for every pair).
  void configure(const MaterialSpec& m);

  /// After every rebuild: sizes the scratch and computes what each pair's damping coefficients
  /// (Eq. 19) take from its masses. Reads mass of owned and ghost particles.
  void prepare(const ParticleStore& p, const ContactStore& c);

  /// The contact laws over every stored pair, and each particle's sums in the same loop.
  ///   Reads: x, v, w, radius, strain (Deformable) of owned and ghost particles; pair
  ///          topology, state, d0, f_te.
  ///   Writes: the average stress (Eq. 22) of every owned particle; Commit also its force,
  ///           torque (Eq. 4, 5) and count of active contacts, f_te, state (bond breakage,
  ///           Eq. 20-21), n_broken of the owned ends and `log`. The sums overwrite the previous
  ///           ones; ghost entries are left unspecified. Where `records` asks: the tally
  ///           (Commit only; overwritten) and every pair's results (resized to the store).
  /// Each contact adds to both of its particles as it is computed. The store is sorted by
  /// (gid_a, gid_b), so a particle receives its terms in increasing partner gid whatever the
  /// decomposition: the sums have the same bits on any number of ranks.
  /// Commit = false: a trial evaluation of the converged scheme (stress only). Topology and bond
  /// states are frozen (freeze()), tangential springs are advanced on copies.
  template <bool Deformable, bool Commit>
  void compute(ParticleStore& p, ContactStore& c, const PassClock& clock, BondBreakLog& log,
               PassRecords records = {});

  /// The converged scheme's commit in two parts, for steps whose frozen map is affine (every
  /// pair that carries force is an intact bond): the strains change only the bonds' normal
  /// elastic force, by k_n (rho_i n.de_i.n + rho_j n.de_j.n), so the pass at the initial guess
  /// eps0 gives everything but that correction (docs/schemes.md, "The commit from the pass at
  /// the guess").
  ///
  /// provisional(): a committed pass of deformable particles at the current strains (eps0),
  /// except that no bond breaks and the new tangential springs go to a side store, c.f_te
  /// keeping the previous step's. It also does freeze()'s work (normals(), frozen()). Reads and
  /// writes what compute<true, true> does, except c.f_te, c.state, n_broken and the log.
  void provisional(ParticleStore& p, ContactStore& c, const PassClock& clock);

  /// Completes the commit after provisional(), at the strains now stored (owned and ghost),
  /// given the strain of every stored particle at provisional()'s guess:
  /// each intact bond's normal force corrected, then the breakage test (Eq. 20-21) on the
  /// corrected forces; a bond that breaks, and an unbonded pair that the new strains bring into
  /// touch (or out of it), is evaluated afresh by the laws. The result is
  /// that of compute<true, true> at the new strains up to round-off, with its writes; the stress
  /// is the contacts' part, as compute leaves it; `records` as for compute.
  /// `adjacency`: the owned particles' pairs (ContactAdjacency of p and c); the corrections'
  /// sums are formed per owned particle, so ghosts' forces and stresses are left as the
  /// provisional pass made them.
  void finish_provisional(ParticleStore& p, ContactStore& c, const PassClock& clock,
                          BondBreakLog& log, const std::vector<Sym3>& strain_x0,
                          const ContactAdjacency& adjacency, PassRecords records = {});

  /// Freezes which unbonded pairs touch at the current strains: during the trial evaluations of
  /// the converged scheme exactly those may carry force, so the map being solved is smooth.
  /// Also writes the pair normals (normals()), which the converged scheme's Jacobian reads.
  void freeze(const ParticleStore& p, const ContactStore& c, bool deformable);

  /// Unit normal of each pair, from a to b, at the positions of the last freeze() or
  /// provisional().
  const std::vector<Vec3>& normals() const { return normal_; }

  /// Per contact, after freeze() or provisional(): whether an unbonded pair may carry force in
  /// trial evaluations.
  const std::vector<std::uint8_t>& frozen() const { return frozen_; }

  /// Bytes per stored contact of the scratch every pass keeps (the mass roots of prepare());
  /// the converged scheme's normals, flags, springs and provisional results come on top.
  static constexpr std::size_t bytes_per_contact() { return sizeof(double); }

 private:
  double kn_ = 0, kt_ = 0, mu_ = 0;
  double cn_unit_ = 0, ct_unit_ = 0;  // xi 2 sqrt(k): a pair's cn, ct over its mass root
  law::BondStrength strength_;
  std::vector<Vec3> normal_;          // unit normal per contact, at the last freeze()
  std::vector<double> mass_root_;     // per contact, law::damping_mass_root, kg^1/2
  std::vector<std::uint8_t> frozen_;  // per contact: may carry force in trial evaluations
  // provisional(): the tangential springs it made (swapped into c.f_te by finish_provisional)
  // and the owned particles' stress sums before the division by the volume.
  // Its per-pair results too, which the correction starts from.
  std::vector<Vec3> f_te_x0_;
  std::vector<Sym3> stress_x0_;
  PairResults results_x0_;
  std::vector<Sym3> delta_deformation_;  // finish_provisional's scratch, per stored particle
  std::vector<std::size_t> changed_;     // and the pairs it evaluates afresh
  std::vector<double> change_, dfn_;     // per pair: change of delta_c, bond force correction

  // One pair's terms for its two particles (force on i; arms from each centre) and its deformed
  // overlap (from touching for a pair that is not an intact bond).
  struct PairTerms {
    bool active = false;
    Vec3 force_i, s_i, s_j;
    double delta_c = 0;
  };
  // Record: whether `records` asks for anything (the loop without is the one that runs).
  template <bool Deformable, PassMode M, bool Record>
  void run(ParticleStore& p, ContactStore& c, const PassClock& clock, BondBreakLog& log,
           PassRecords records);
  // Pair k's laws at centre distance `dist` and normal n, its previous spring already rotated
  // into the contact plane; the new spring goes to spring_out (not in trials).
  template <bool Deformable, PassMode M>
  PairTerms evaluate(ParticleStore& p, ContactStore& c, std::size_t k, double dist, const Vec3& n,
                     Vec3 spring, Vec3& spring_out, const PassClock& clock, BondBreakLog& log);
  // finish_provisional's path for a pair whose law changes: its provisional terms taken out, the
  // laws at the current strains, the new terms added (stress already divided by the volume).
  void reevaluate(ParticleStore& p, ContactStore& c, std::size_t k, const PassClock& clock,
                  BondBreakLog& log);
  // Adds pair k to the tally: its force on a, overlap and new spring.
  void tally_pair(PairTally& t, const ParticleStore& p, const ContactStore& c, std::size_t k,
                  const Vec3& force_a, double delta_c, const Vec3& spring) const;
};

}  // namespace ddem
