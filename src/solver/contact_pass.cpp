#include "ddem/solver/contact_pass.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "ddem/laws/deformation.hpp"

namespace ddem {

void ContactPass::configure(const MaterialSpec& m) {
  kn_ = m.kn;
  kt_ = m.kn * m.kt_over_kn;
  mu_ = m.friction;
  // damping_coefficient()'s first factor, for both coefficients.
  cn_unit_ = law::damping_unit(m.xi_n, kn_);
  ct_unit_ = law::damping_unit(m.xi_t, kt_);
  strength_ = {m.bond.normal_strength, m.bond.shear_strength};
}

void ContactPass::prepare(const ParticleStore& p, const ContactStore& c) {
  mass_root_.resize(c.size());
  for (std::size_t k = 0; k < c.size(); ++k)
    mass_root_[k] = law::damping_mass_root(p.mass[c.a[k]], p.mass[c.b[k]]);
}

namespace {

// Per-particle sums of the pass: zeroed for owned and ghost entries (ghost entries of these
// [owned] fields are unspecified, and accumulating into them costs less than a branch). The
// stress and the contact count only where the pass forms them (PairSums).
void clear_sums(ParticleStore& p, bool commit, bool stress, bool count) {
  const std::size_t n = p.size();
  if (stress) std::fill_n(p.stress.begin(), n, Sym3{});
  if (!commit) return;
  std::fill_n(p.force.begin(), n, Vec3{});
  std::fill_n(p.torque.begin(), n, Vec3{});
  if (count) std::fill_n(p.n_contacts.begin(), n, 0);
}

// Centre distance and unit normal from a to b, written once: the block loop, the correction's
// re-evaluations and freeze() must agree to the bit.
struct PairGeometry {
  double dist;  // m
  Vec3 n;
};
inline PairGeometry pair_geometry(const Vec3& xa, const Vec3& xb) {
  const Vec3 d = xb - xa;
  const double dist = norm(d);
  return {dist, (1.0 / dist) * d};
}

// Eq. 29-30: rho_i n.eps_i.n + rho_j n.eps_j.n, the pair's overlap gained from its particles'
// strains, as the plain 6-term sum of deformation_dot_nn (the bits every path must share).
inline double pair_deformation_nn(double ri, const Sym3& eps_i, double rj, const Sym3& eps_j,
                                  const Vec3& n) {
  return law::deformation_dot_nn(law::deformation_of(ri, eps_i) + law::deformation_of(rj, eps_j),
                                 n);
}

// A block of pairs, each evaluated as an intact bond (Eq. 8-16 with the deformed overlap of
// Eq. 29-31) in one loop without branches, one array per component, so that it vectorises: the
// centre distance, the unit normal, the previous spring turned into the new contact plane
// (Eq. 13), and what the bond law makes of them. The pass then takes each pair in order: an
// intact bond that does not fail (nearly every pair of a bonded specimen) commits these
// values; any other pair goes through the laws from the block's geometry and rotated spring.
// The arithmetic is that of the laws (the same inline functions in the same order), so either
// path gives the bits of the other.
struct BondBlock {
  static constexpr std::size_t size = 128;
  alignas(64) double dist[size], nx[size], ny[size], nz[size];
  alignas(64) double sx[size], sy[size], sz[size];  // previous spring, rotated (Eq. 13)
  alignas(64) double tx[size], ty[size], tz[size];  // the bond's new spring (Eq. 14)
  alignas(64) double fx[size], fy[size], fz[size];  // the bond's force on a (Eq. 9-10)
  alignas(64) double delta[size];                   // the bond's deformed overlap, m
  alignas(64) double fails[size];                   // the bond's Eq. 20-21 test (0: it holds)

  Vec3 normal(std::size_t q) const { return {nx[q], ny[q], nz[q]}; }
  Vec3 spring(std::size_t q) const { return {sx[q], sy[q], sz[q]}; }
  Vec3 new_spring(std::size_t q) const { return {tx[q], ty[q], tz[q]}; }
  Vec3 force(std::size_t q) const { return {fx[q], fy[q], fz[q]}; }
};

// The block's loop. Restrict-qualified parameters, not a struct of pointers: GCC's vectoriser
// needs them to know that the block's stores do not alias the inputs. Compiled for AVX2 as
// well as for the build's target, the loader picking what the processor has; neither uses FMA
// (it would round differently), so the bits do not depend on the processor.
template <bool Deformable>
[[gnu::noinline, gnu::target_clones("avx2", "default")]] void bond_block(
    const std::uint32_t* __restrict a, const std::uint32_t* __restrict b, const Vec3* __restrict x,
    const Vec3* __restrict v, const Vec3* __restrict w, const double* __restrict radius,
    const Sym3* __restrict strain, const Vec3* __restrict f_te, const double* __restrict d0,
    const double* __restrict mass_root, double cn_unit, double ct_unit, double kn, double kt_dt,
    law::BondStrength strength, std::size_t k0, std::size_t count, BondBlock& __restrict blk) {
  for (std::size_t q = 0; q < count; ++q) {
    const std::size_t k = k0 + q;
    const std::uint32_t i = a[k], j = b[k];
    const auto [dist, n] = pair_geometry(x[i], x[j]);
    const Vec3 spring = law::rotate_to_contact_plane(f_te[k], n);
    double deform = 0.0;  // Eq. 29-30
    const double ri = radius[i], rj = radius[j];
    if constexpr (Deformable) deform = pair_deformation_nn(ri, strain[i], rj, strain[j], n);
    const double delta_c = d0[k] - dist + deform;
    // bonded_contact_rotated's arithmetic, term by term.
    const Vec3 s_i = ri * n, s_j = -rj * n;
    const Vec3 v_rel = (v[j] + cross(w[j], s_j)) - (v[i] + cross(w[i], s_i));
    const Vec3 v_rt = law::tangential_part(v_rel, n);
    const Vec3 new_spring = spring + kt_dt * v_rt;
    const double v_rn = dot(v_rel, n);
    const double fn = kn * delta_c - (cn_unit * mass_root[k]) * v_rn;  // Eq. 19's cn, ct
    const Vec3 f_t = new_spring + (ct_unit * mass_root[k]) * v_rt;
    const Vec3 f = f_t - fn * n;
    blk.dist[q] = dist;
    blk.nx[q] = n.x, blk.ny[q] = n.y, blk.nz[q] = n.z;
    blk.sx[q] = spring.x, blk.sy[q] = spring.y, blk.sz[q] = spring.z;
    blk.tx[q] = new_spring.x, blk.ty[q] = new_spring.y, blk.tz[q] = new_spring.z;
    blk.fx[q] = f.x, blk.fy[q] = f.y, blk.fz[q] = f.z;
    blk.delta[q] = delta_c;
    blk.fails[q] = law::bond_failure_code(strength, fn, f_t);
  }
}

// The per-particle sums a pass adds to (pointers into the store's arrays, which no pass
// resizes), and how one pair adds to them: the pass and the correction's re-evaluations.
struct PairSums {
  Vec3* __restrict force;
  Vec3* __restrict torque;
  Sym3* __restrict stress;
  std::int32_t* __restrict n_contacts;
  explicit PairSums(ParticleStore& p)
      : force(p.force.data()),
        torque(p.torque.data()),
        stress(p.stress.data()),
        n_contacts(p.n_contacts.data()) {}

  // One active pair's terms added to both of its particles (Eq. 4, 5, 22); s_i, s_j are the
  // arms from each centre to the contact point. A trial needs the stress only. A commit on a
  // step whose outputs do not read them leaves out the contact count (Count false) and, for
  // rigid particles, whose motion does not depend on it, the stress (Stress false): half of
  // the doubles a pair scatters.
  template <bool Commit, bool Stress = true, bool Count = true>
  void add(std::uint32_t i, std::uint32_t j, const Vec3& s_i, const Vec3& s_j, const Vec3& fi) {
    if constexpr (Commit) {
      const Vec3 fj = -fi;
      force[i] += fi;
      force[j] += fj;
      torque[i] += cross(s_i, fi);
      torque[j] += cross(s_j, fj);
      if constexpr (Stress) {
        stress[i] += law::stress_contribution(s_i, fi);
        stress[j] += law::stress_contribution(s_j, fj);
      }
      if constexpr (Count) {
        ++n_contacts[i];
        ++n_contacts[j];
      }
    } else {
      // arm (x) f is the same for both ends' signs: (-arm) (x) (-f).
      stress[i] += law::stress_contribution(s_i, fi);
      stress[j] += law::stress_contribution(-s_j, fi);
    }
  }
};

// Eq. 22: the summed arm (x) force over the sphere's volume.
void finish_stress(ParticleStore& p) {
  for (std::size_t i = 0; i < p.n_owned; ++i)
    p.stress[i] = (1.0 / sphere_volume(p.radius[i])) * p.stress[i];
}

}  // namespace

// One pair's laws (Eq. 8-21) with the deformed overlap (Eq. 29-31). Returns the pair's force,
// activity and overlap; a commit also breaks bonds (Eq. 20-21) and logs them; trials and the
// provisional commit never break.
template <bool Deformable, PassMode M>
inline ContactPass::PairTerms ContactPass::evaluate(ParticleStore& p, ContactStore& c,
                                                    std::size_t k, double dist, const Vec3& n,
                                                    Vec3 spring, Vec3& spring_out,
                                                    const PassClock& clock, BondBreakLog& log) {
  constexpr bool Trial = M == PassMode::trial;
  constexpr bool Commit = M == PassMode::commit;
  const std::uint32_t i = c.a[k], j = c.b[k];
  const double ri = p.radius[i], rj = p.radius[j];
  double deform = 0.0;  // Eq. 29-30: rho_i n.eps_i.n + rho_j n.eps_j.n
  if constexpr (Deformable) deform = pair_deformation_nn(ri, p.strain[i], rj, p.strain[j], n);
  // Deformed overlap from touching (for broken bonds: from d0 if shorter).
  const double touch = law::touching_distance(c.state[k], ri, rj, c.d0[k]);
  const double delta_free = touch - dist + deform;
  const bool bonded = c.state[k] == BondState::intact;
  // Frozen topology in trials: unbonded pairs keep the contact state of the solve's start.
  const bool frozen_touching = Trial && !bonded && frozen_[k];
  PairTerms out;
  out.delta_c = delta_free;
  if (Trial && !bonded && !frozen_touching) return out;
  if (!bonded && delta_free <= 0.0 && !frozen_touching) {  // open pair: no law call
    if constexpr (!Trial) spring_out = {};
    return out;
  }
  out.s_i = ri * n, out.s_j = -rj * n;
  law::ContactKinematics kin;
  kin.n = n;
  kin.delta_c = bonded ? c.d0[k] - dist + deform : delta_free;
  kin.delta_c_free = delta_free;
  kin.v_rel = (p.v[j] + cross(p.w[j], out.s_j)) - (p.v[i] + cross(p.w[i], out.s_i));
  kin.dt = clock.dt;
  kin.frozen_in_contact = frozen_touching;
  const law::ContactParams prm{kn_, kt_, cn_unit_ * mass_root_[k], ct_unit_ * mass_root_[k], mu_};
  const law::ContactForce f =
      bonded
          ? law::bonded_contact_rotated(prm, Commit ? strength_ : law::BondStrength{}, kin, spring)
          : law::frictional_contact_rotated(prm, kin, spring);
  if constexpr (!Trial) spring_out = spring;
  if (Commit && f.broke) {
    c.state[k] = BondState::broken;
    if (i < p.n_owned) {  // the owner of `a` (the lower id) records the event
      ++log.count;
      ++p.n_broken[i];
      log.pending.push_back({clock.step, clock.time, p.gid[i], p.gid[j], p.x[i] + ri * n, n,
                             f.failure_fn, f.failure_ft, f.failure});
    }
    if (j < p.n_owned) ++p.n_broken[j];
  }
  out.delta_c = f.broke ? delta_free : kin.delta_c;
  out.active = f.active;
  out.force_i = f.force_i;
  return out;
}

// Contacts are taken in blocks: a first loop evaluates every pair of the block as an intact bond
// (BondBlock), a second takes the pairs in order, commits the bonds that hold and applies the
// laws to the others, and adds each pair's terms to both of its particles. The first loop's
// square roots and divisions are independent from one pair to the next and vectorise; the
// second has one branch per pair, nearly always the same way. Flattened: the laws are inlined,
// and the parts of their results this pass does not use are never computed.
template <bool Deformable, PassMode M, bool Record>
[[gnu::flatten]] void ContactPass::run(ParticleStore& p, ContactStore& c, const PassClock& clock,
                                       BondBreakLog& log, PassRecords records) {
  constexpr bool Provisional = M == PassMode::provisional;
  constexpr bool Trial = M == PassMode::trial;
  // The particles' stress: every pass of deformable particles needs it, a rigid commit only
  // where its records are asked for (the steps whose outputs read it); the contact count, a
  // commit where its records are asked for (the provisional pass's finish corrects it).
  constexpr bool Stress = Deformable || M != PassMode::commit || Record;
  constexpr bool Count = M != PassMode::commit || Record;
  BondBlock blk;
  clear_sums(p, !Trial, Stress, Count);
  if constexpr (Provisional) {
    f_te_x0_.resize(c.size());
    frozen_.resize(c.size());
    normal_.resize(c.size());
  }
  PairTally* tally = M == PassMode::commit ? records.tally : nullptr;
  PairResults* results = records.results;
  if (tally) *tally = PairTally{};
  if (results) results->resize(c.size());
  const law::BondStrength strength = M == PassMode::commit ? strength_ : law::BondStrength{};
  PairSums sums(p);
  const std::uint32_t* a = c.a.data();
  const std::uint32_t* b = c.b.data();
  const BondState* state = c.state.data();
  const double* radius = p.radius.data();
  const std::size_t n_owned = p.n_owned;
  // Where the new springs go: a trial's are not kept.
  Vec3* springs = M == PassMode::commit ? c.f_te.data() : Provisional ? f_te_x0_.data() : nullptr;
  Vec3 unused;
  // What a recording pass keeps of pair k (the pass that does not record has none of this).
  const auto record = [&](std::size_t k, bool active, const Vec3& f, double delta_c) {
    if (results) {
      results->force[k] = f;
      results->delta_c[k] = delta_c;
      results->active[k] = active ? 1 : 0;
    }
    if (tally && active && a[k] < n_owned) tally_pair(*tally, p, c, k, f, delta_c, springs[k]);
  };
  for (std::size_t k0 = 0; k0 < c.size(); k0 += BondBlock::size) {
    const std::size_t count = std::min(BondBlock::size, c.size() - k0);
    bond_block<Deformable>(a, b, p.x.data(), p.v.data(), p.w.data(), radius, p.strain.data(),
                           c.f_te.data(), c.d0.data(), mass_root_.data(), cn_unit_, ct_unit_, kn_,
                           kt_ * clock.dt, strength, k0, count, blk);
    for (std::size_t q = 0; q < count; ++q) {
      const std::size_t k = k0 + q;
      const std::uint32_t i = a[k], j = b[k];
      const Vec3 n = blk.normal(q);
      if constexpr (Provisional) normal_[k] = n;
      // Both ends at once. The store is sorted by (gid_a, gid_b), so each particle receives its
      // terms in increasing partner gid: the same order, hence the same bits, on any
      // decomposition.
      if (state[k] == BondState::intact && blk.fails[q] == 0.0) {
        if constexpr (!Trial) springs[k] = blk.new_spring(q);
        const Vec3 f = blk.force(q);
        sums.add<!Trial, Stress, Count>(i, j, radius[i] * n, -radius[j] * n, f);
        if constexpr (Record) record(k, true, f, blk.delta[q]);
        continue;
      }
      Vec3& spring_out = Trial ? unused : springs[k];
      const PairTerms t =
          evaluate<Deformable, M>(p, c, k, blk.dist[q], n, blk.spring(q), spring_out, clock, log);
      if (t.active) sums.add<!Trial, Stress, Count>(i, j, t.s_i, t.s_j, t.force_i);
      if constexpr (Record) record(k, t.active, t.force_i, t.delta_c);
    }
  }
  if constexpr (Provisional) {
    // freeze()'s flags: an unbonded pair is active here exactly where it touches (delta > 0).
    for (std::size_t k = 0; k < c.size(); ++k)
      frozen_[k] = c.state[k] != BondState::intact && results->active[k] ? 1 : 0;
    // The sums before the division by the volumes, for finish_provisional.
    stress_x0_.assign(p.stress.begin(), p.stress.begin() + static_cast<std::ptrdiff_t>(p.n_owned));
  }
  if constexpr (Stress) finish_stress(p);
}

void ContactPass::tally_pair(PairTally& t, const ParticleStore& p, const ContactStore& c,
                             std::size_t k, const Vec3& force_a, double delta_c,
                             const Vec3& spring) const {
  // The stored energy needs the stiffnesses only (no damping coefficients).
  const law::ContactParams stiffness{kn_, kt_, 0, 0, 0};
  t.elastic_energy += law::contact_elastic_energy(stiffness, delta_c, spring);
  t.active += 1;
  t.branch_stress += sym_outer(p.x[c.b[k]] - p.x[c.a[k]], force_a);  // Eq. 42's L^c (x) f^c
}

template <bool Deformable, bool Commit>
void ContactPass::compute(ParticleStore& p, ContactStore& c, const PassClock& clock,
                          BondBreakLog& log, PassRecords records) {
  constexpr PassMode M = Commit ? PassMode::commit : PassMode::trial;
  if (records.any())
    run<Deformable, M, true>(p, c, clock, log, records);
  else
    run<Deformable, M, false>(p, c, clock, log, records);
}

template void ContactPass::compute<true, true>(ParticleStore&, ContactStore&, const PassClock&,
                                               BondBreakLog&, PassRecords);
template void ContactPass::compute<false, true>(ParticleStore&, ContactStore&, const PassClock&,
                                                BondBreakLog&, PassRecords);
template void ContactPass::compute<true, false>(ParticleStore&, ContactStore&, const PassClock&,
                                                BondBreakLog&, PassRecords);

void ContactPass::provisional(ParticleStore& p, ContactStore& c, const PassClock& clock) {
  BondBreakLog none;  // nothing breaks in this pass
  run<true, PassMode::provisional, true>(p, c, clock, none, {nullptr, &results_x0_});
}

void ContactPass::reevaluate(ParticleStore& p, ContactStore& c, std::size_t k,
                             const PassClock& clock, BondBreakLog& log) {
  const std::uint32_t i = c.a[k], j = c.b[k];
  PairResults& r = results_x0_;
  if (r.active[k]) {  // the provisional terms out
    const Vec3& n0 = normal_[k];
    PairSums(p).add<true>(i, j, p.radius[i] * n0, -p.radius[j] * n0, -r.force[k]);
    p.n_contacts[i] -= 2;
    p.n_contacts[j] -= 2;
  }
  const auto [dist, n] = pair_geometry(p.x[i], p.x[j]);
  const PairTerms t = evaluate<true, PassMode::commit>(
      p, c, k, dist, n, law::rotate_to_contact_plane(c.f_te[k], n), f_te_x0_[k], clock, log);
  if (t.active) PairSums(p).add<true>(i, j, t.s_i, t.s_j, t.force_i);
  r.force[k] = t.force_i;
  r.delta_c[k] = t.delta_c;
  r.active[k] = t.active ? 1 : 0;
}

namespace {

// finish_provisional's first loop: per pair the change of the deformed overlap, and per intact
// bond the normal force correction k_n change, or NaN where the corrected force breaks the bond
// (the tangential part, spring and dashpot, does not depend on the strains). AVX2 and the
// build's, as the pass's bond kernel.
[[gnu::noinline, gnu::target_clones("avx2", "default")]] void correction_terms(
    const std::uint32_t* __restrict a, const std::uint32_t* __restrict b,
    const BondState* __restrict state, const Vec3* __restrict normal, const Sym3* __restrict dd,
    const Vec3* __restrict pair_force, double kn, law::BondStrength strength, std::size_t count,
    double* __restrict change, double* __restrict dfn) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (std::size_t k = 0; k < count; ++k) {
    const Vec3 n = normal[k];
    const double ch = law::deformation_dot_nn(dd[a[k]] + dd[b[k]], n);
    change[k] = ch;
    const Vec3 f0 = pair_force[k];
    const double fn0 = -dot(f0, n);  // compression positive
    const Vec3 f_t = f0 + fn0 * n;   // the spring and dashpot: independent of the strains
    const double correction = kn * ch;
    const double fails = law::bond_failure_code(strength, fn0 + correction, f_t);
    dfn[k] = state[k] == BondState::intact && fails == 0.0 ? correction : nan;
  }
}

// finish_provisional's sums of the corrections, per owned particle over its pairs in
// partner-gid order, which is the order a pass adds them in (ContactAdjacency): -dfn n on a and
// +dfn n on b, and the stress arm (x) force (rho n) (x) (-dfn n) on both ends, no moment. A
// gather, not a scatter: no chains of stores and reloads from one pair to the next, and the
// same bits. Ghosts' sums are not formed (the step reads the owned particles' only).
void add_corrections(ParticleStore& p, const ContactAdjacency& adjacency,
                     const double* __restrict dfn, const Vec3* __restrict normal) {
  const std::uint32_t* __restrict entry_offset = adjacency.offset.data();
  const std::uint32_t* __restrict entry_pair = adjacency.contact.data();
  const std::uint8_t* __restrict entry_is_a = adjacency.is_a.data();
  Vec3* __restrict force = p.force.data();
  Sym3* __restrict stress = p.stress.data();
  const double* __restrict radius = p.radius.data();
  for (std::size_t i = 0; i < p.n_owned; ++i) {
    Vec3 f = force[i];
    Sym3 st = stress[i];
    const double rho = radius[i];
    for (std::uint32_t e = entry_offset[i]; e < entry_offset[i + 1]; ++e) {
      const std::uint32_t k = entry_pair[e];
      const double d = dfn[k];
      const Vec3 n = normal[k];
      const Vec3 df = -d * n;  // on a
      f += entry_is_a[e] ? df : -df;
      st += (-d * rho) * sym_outer(n, n);
    }
    force[i] = f;
    stress[i] = st;
  }
}

}  // namespace

void ContactPass::finish_provisional(ParticleStore& p, ContactStore& c, const PassClock& clock,
                                     BondBreakLog& log, const std::vector<Sym3>& strain_x0,
                                     const ContactAdjacency& adjacency, PassRecords records) {
  const std::size_t n_all = p.size();
  delta_deformation_.resize(n_all);
  for (std::size_t i = 0; i < n_all; ++i)
    delta_deformation_[i] = law::deformation_of(p.radius[i], p.strain[i]) -
                            law::deformation_of(p.radius[i], strain_x0[i]);
  // The sums go on from the provisional pass's, before its division by the volumes.
  std::copy(stress_x0_.begin(), stress_x0_.end(), p.stress.begin());
  const double kn = kn_;
  // Raw pointers: the loop writes doubles only, so nothing it stores can move the arrays.
  const std::uint32_t* __restrict a = c.a.data();
  const std::uint32_t* __restrict b = c.b.data();
  const BondState* __restrict state = c.state.data();
  const std::uint8_t* __restrict active = results_x0_.active.data();
  const Vec3* __restrict normal = normal_.data();
  const Sym3* __restrict dd = delta_deformation_.data();
  Vec3* __restrict pair_force = results_x0_.force.data();
  double* __restrict delta_c = results_x0_.delta_c.data();
  // Per pair, in one vectorised loop (correction_terms): the change of the deformed overlap
  // (Eq. 29-30) and, for an intact bond, its normal force correction k_n change, or NaN where
  // the corrected force breaks it (Eq. 20-21). Then the pairs' own records, and the list of
  // those to evaluate afresh.
  change_.resize(c.size());
  dfn_.resize(c.size());
  correction_terms(a, b, state, normal, dd, pair_force, kn, strength_, c.size(), change_.data(),
                   dfn_.data());
  double* __restrict dfn = dfn_.data();
  const double* __restrict change = change_.data();
  // The corrected per-pair results are read only by this commit's records (the next pass
  // writes them afresh; a pair evaluated afresh below gets its own): without records the loop
  // only finds those pairs.
  const bool keep = records.any();
  changed_.clear();
  for (std::size_t k = 0; k < c.size(); ++k) {
    if (state[k] == BondState::intact) {
      if (!std::isnan(dfn[k])) {  // the bond holds
        if (keep) {
          pair_force[k] = pair_force[k] - dfn[k] * normal[k];
          delta_c[k] += change[k];
        }
        continue;
      }
      dfn[k] = 0.0;  // it breaks: evaluated afresh below
    } else {
      dfn[k] = 0.0;
      if (!active[k] && delta_c[k] + change[k] <= 0.0) {
        if (keep) delta_c[k] += change[k];  // an open pair stays open
        continue;
      }
    }
    changed_.push_back(k);  // a bond breaks, or an unbonded pair touches (or touched)
  }
  add_corrections(p, adjacency, dfn, normal);
  // In increasing k, as a pass logs its breakages.
  for (const std::size_t k : changed_) reevaluate(p, c, k, clock, log);
  finish_stress(p);
  std::swap(c.f_te, f_te_x0_);
  // The records of the finished commit, from its per-pair results, in store order.
  if (records.results) *records.results = results_x0_;
  if (PairTally* t = records.tally) {
    *t = PairTally{};
    const PairResults& r = results_x0_;
    for (std::size_t k = 0; k < c.size(); ++k)
      if (r.active[k] && c.a[k] < p.n_owned)
        tally_pair(*t, p, c, k, r.force[k], r.delta_c[k], c.f_te[k]);
  }
}

void ContactPass::freeze(const ParticleStore& p, const ContactStore& c, bool deformable) {
  frozen_.assign(c.size(), 0);
  normal_.resize(c.size());
  for (std::size_t k = 0; k < c.size(); ++k) {
    const auto i = c.a[k], j = c.b[k];
    const auto [dist, n] = pair_geometry(p.x[i], p.x[j]);
    normal_[k] = n;
    const double deform =
        deformable ? pair_deformation_nn(p.radius[i], p.strain[i], p.radius[j], p.strain[j], n)
                   : 0.0;
    const double touch = law::touching_distance(c.state[k], p.radius[i], p.radius[j], c.d0[k]);
    frozen_[k] = touch - dist + deform > 0.0 ? 1 : 0;
  }
}

}  // namespace ddem
