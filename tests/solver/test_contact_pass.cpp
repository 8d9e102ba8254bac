// Contact pass (include/ddem/solver/contact_pass.hpp): each pair adds its terms to both of its
// particles as the loop goes. Checked against an independent sum per particle in increasing
// partner gid (the decomposition-independent order), bit for bit, on a random cloud with ghosts,
// intact, broken and never-bonded pairs, open and touching ones; and each pair's force against
// the law called directly (the pass rotates the springs in a separate loop).
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <numeric>
#include <random>
#include <vector>

#include "ddem/core/contacts.hpp"
#include "ddem/laws/deformation.hpp"
#include "ddem/neighbor/neighbor.hpp"
#include "ddem/solver/contact_pass.hpp"
#include "ddem/solver/start_checks.hpp"

namespace ddem {
namespace {

bool same_bits(const Vec3& a, const Vec3& b) { return std::memcmp(&a, &b, sizeof(Vec3)) == 0; }
bool same_bits(const Sym3& a, const Sym3& b) { return std::memcmp(&a, &b, sizeof(Sym3)) == 0; }
bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof(double)) == 0; }

MaterialSpec material() {
  MaterialSpec m;
  m.density = 2500;
  m.kn = 1e6;
  m.kt_over_kn = 0.3;
  m.xi_n = 0.2;
  m.xi_t = 0.1;
  m.friction = 0.5;
  m.deformable = true;
  m.E_p = 1e9;
  m.nu_p = 0.25;
  return m;
}

// A random cloud: gids shuffled against the local order, the last fifth ghosts, random motion,
// strains and springs; bonds by a gap rule, a third of them broken.
struct Cloud {
  ParticleStore p;
  ContactStore c;
  PairResults r;  // each pass's per-pair results, asked for by every pass below
  PassRecords keep() { return {nullptr, &r}; }

  explicit Cloud(unsigned seed) {
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    const int n = 600;
    std::vector<std::int64_t> gids(n);
    std::iota(gids.begin(), gids.end(), 100);
    std::shuffle(gids.begin(), gids.end(), rng);
    for (int k = 0; k < n; ++k) {
      const Vec3 x{0.02 * u(rng), 0.02 * u(rng), 0.02 * u(rng)};
      p.push_back(gids[static_cast<std::size_t>(k)], x, 1e-3 * (1.2 + 0.3 * u(rng)), 2500.0);
    }
    p.n_owned = n - n / 5;
    for (std::size_t i = 0; i < p.size(); ++i) {
      p.v[i] = {0.1 * u(rng), 0.1 * u(rng), 0.1 * u(rng)};
      p.w[i] = {10 * u(rng), 10 * u(rng), 10 * u(rng)};
      const Sym3 eps{1e-3 * u(rng), 1e-3 * u(rng), 1e-3 * u(rng),
                     1e-3 * u(rng), 1e-3 * u(rng), 1e-3 * u(rng)};
      p.strain[i] = eps;
    }
    c.rebuild(p, find_candidate_pairs_brute_force(p, 0.0, 0.5e-3));
    c.create_bonds(p, 0.1, false);
    for (std::size_t k = 0; k < c.size(); ++k) {
      if (c.state[k] == BondState::intact && k % 3 == 0) c.state[k] = BondState::broken;
      c.f_te[k] = {1e-2 * u(rng), 1e-2 * u(rng), 1e-2 * u(rng)};
    }
  }
};

TEST(ContactPass, CloudHasEveryKindOfPair) {
  Cloud cl(1);
  int intact = 0, broken = 0, none = 0;
  for (auto s : cl.c.state)
    (s == BondState::intact ? intact : s == BondState::broken ? broken : none)++;
  EXPECT_GT(intact, 50);
  EXPECT_GT(broken, 20);
  EXPECT_GT(none, 50);
}

// Per owned particle: its pairs in increasing partner gid, summed the way Eq. 4, 5, 22 read.
struct Sums {
  Vec3 force, torque;
  Sym3 stress;
  int count = 0;
};

Sums reference_sums(const ParticleStore& p, const ContactStore& c, const PairResults& r,
                    std::size_t i, bool commit) {
  std::vector<std::size_t> mine;
  for (std::size_t k = 0; k < c.size(); ++k)
    if (c.a[k] == i || c.b[k] == i) mine.push_back(k);
  const auto partner = [&](std::size_t k) { return p.gid[c.a[k] == i ? c.b[k] : c.a[k]]; };
  std::sort(mine.begin(), mine.end(),
            [&](std::size_t l, std::size_t r) { return partner(l) < partner(r); });
  Sums s;
  for (std::size_t k : mine) {
    if (!r.active[k]) continue;
    const Vec3 d = p.x[c.b[k]] - p.x[c.a[k]];
    const Vec3 n = (1.0 / norm(d)) * d;
    const bool is_a = c.a[k] == i;
    const Vec3 f = is_a ? r.force[k] : -r.force[k];
    const Vec3 arm = (is_a ? p.radius[i] : -p.radius[i]) * n;
    s.force += f;
    s.torque += cross(arm, f);
    // A trial sums arm (x) force of the `a` side for both ends (the same product).
    s.stress += commit ? sym_outer(arm, f) : sym_outer(p.radius[i] * n, r.force[k]);
    ++s.count;
  }
  s.stress = (1.0 / sphere_volume(p.radius[i])) * s.stress;
  return s;
}

template <bool Deformable>
void expect_sums_in_partner_order(unsigned seed) {
  Cloud cl(seed);
  ContactPass pass;
  MaterialSpec m = material();
  m.deformable = Deformable;
  pass.configure(m);
  pass.prepare(cl.p, cl.c);
  BondBreakLog log;
  pass.compute<Deformable, true>(cl.p, cl.c, {1e-6, 1, 1e-6}, log, cl.keep());
  int active = 0;
  for (auto a : cl.r.active) active += a;
  ASSERT_GT(active, 100);
  for (std::size_t i = 0; i < cl.p.n_owned; ++i) {
    const Sums s = reference_sums(cl.p, cl.c, cl.r, i, true);
    ASSERT_TRUE(same_bits(cl.p.force[i], s.force)) << "particle " << i;
    ASSERT_TRUE(same_bits(cl.p.torque[i], s.torque)) << "particle " << i;
    ASSERT_TRUE(same_bits(cl.p.stress[i], s.stress)) << "particle " << i;
    ASSERT_EQ(cl.p.n_contacts[i], s.count) << "particle " << i;
  }
}

TEST(ContactPass, RigidSumsEqualThePartnerOrderSumBitForBit) {
  expect_sums_in_partner_order<false>(2);
}

TEST(ContactPass, DeformableSumsEqualThePartnerOrderSumBitForBit) {
  expect_sums_in_partner_order<true>(3);
}

TEST(ContactPass, ASecondPassOverwritesTheSums) {
  Cloud cl(4);
  ContactPass pass;
  pass.configure(material());
  pass.prepare(cl.p, cl.c);
  BondBreakLog log;
  const ContactStore before = cl.c;
  pass.compute<true, true>(cl.p, cl.c, {1e-6, 1, 1e-6}, log);
  const std::vector<Vec3> first = cl.p.force;
  cl.c = before;
  pass.compute<true, true>(cl.p, cl.c, {1e-6, 1, 1e-6}, log);
  for (std::size_t i = 0; i < cl.p.n_owned; ++i) ASSERT_TRUE(same_bits(cl.p.force[i], first[i]));
}

TEST(ContactPass, TrialStressEqualsThePartnerOrderSumBitForBit) {
  Cloud cl(5);
  ContactPass pass;
  pass.configure(material());
  pass.prepare(cl.p, cl.c);
  pass.freeze(cl.p, cl.c, true);
  const std::vector<Vec3> springs = cl.c.f_te;
  BondBreakLog log;
  pass.compute<true, false>(cl.p, cl.c, {1e-6, 1, 1e-6}, log, cl.keep());
  EXPECT_EQ(cl.c.f_te, springs);  // a trial advances copies of the springs
  for (std::size_t i = 0; i < cl.p.n_owned; ++i)
    ASSERT_TRUE(same_bits(cl.p.stress[i], reference_sums(cl.p, cl.c, cl.r, i, false).stress))
        << "particle " << i;
}

// One committed deformable pass over the cloud at time step dt; the store as it was before.
ContactStore commit_once(Cloud& cl, const MaterialSpec& m, double dt, BondBreakLog& log) {
  ContactPass pass;
  pass.configure(m);
  pass.prepare(cl.p, cl.c);
  ContactStore before = cl.c;
  pass.compute<true, true>(cl.p, cl.c, {dt, 1, dt}, log, cl.keep());
  return before;
}

// Each pair's force and new spring against the law called on its own (which rotates the spring
// itself): rotating the springs in a separate loop changes no bit.
TEST(ContactPass, EachPairMatchesTheLawCalledDirectly) {
  Cloud cl(6);
  const MaterialSpec m = material();
  BondBreakLog log;
  const double dt = 1e-6;
  const ContactStore before = commit_once(cl, m, dt, log);
  int checked = 0;
  for (std::size_t k = 0; k < cl.c.size(); ++k) {
    if (!cl.r.active[k]) continue;
    const auto i = cl.c.a[k], j = cl.c.b[k];
    const Vec3 d = cl.p.x[j] - cl.p.x[i];
    const Vec3 n = (1.0 / norm(d)) * d;
    const Vec3 s_i = cl.p.radius[i] * n, s_j = -cl.p.radius[j] * n;
    law::ContactKinematics kin;
    kin.n = n;
    kin.delta_c = cl.r.delta_c[k];
    kin.delta_c_free = cl.r.delta_c[k];
    kin.v_rel = (cl.p.v[j] + cross(cl.p.w[j], s_j)) - (cl.p.v[i] + cross(cl.p.w[i], s_i));
    kin.dt = dt;
    law::ContactParams prm = pair_contact_params(m, cl.p.mass[i], cl.p.mass[j]);
    Vec3 spring = before.f_te[k];
    const law::ContactForce f = before.state[k] == BondState::intact
                                    ? law::bonded_contact(prm, law::BondStrength{}, kin, spring)
                                    : law::frictional_contact(prm, kin, spring);
    ASSERT_TRUE(same_bits(f.force_i, cl.r.force[k])) << "pair " << k;
    ASSERT_TRUE(same_bits(spring, cl.c.f_te[k])) << "pair " << k;
    ++checked;
  }
  EXPECT_GT(checked, 100);
}

// Bonds that break in a commit leave the pass's bond kernel for the laws in the middle of a
// block (the pass evaluates each block of pairs as intact bonds first): with strengths at the
// 75th percentile of the bonds' forces, every pair still equals the bonded law called directly
// (which breaks the bond and evaluates it as a frictional contact from the touching distance), bit
// for bit, with the same states and one log entry per bond whose `a` end is owned.
TEST(ContactPass, BondsThatBreakInABlockMatchTheBondedLawCalledDirectly) {
  Cloud cl(7);
  MaterialSpec m = material();
  // The 75th percentiles of the intact bonds' tension and tangential force, from an unbreakable
  // pass.
  {
    Cloud probe(7);
    BondBreakLog none;
    commit_once(probe, m, 1e-6, none);
    std::vector<double> tension, shear;
    for (std::size_t k = 0; k < probe.c.size(); ++k) {
      if (probe.c.state[k] != BondState::intact) continue;
      const Vec3 d = probe.p.x[probe.c.b[k]] - probe.p.x[probe.c.a[k]];
      const Vec3 n = (1.0 / norm(d)) * d;
      const double fn = -dot(probe.r.force[k], n);  // compression positive
      tension.push_back(-fn);
      shear.push_back(norm(probe.r.force[k] + fn * n));
    }
    ASSERT_GT(tension.size(), 100u);
    std::nth_element(tension.begin(), tension.begin() + tension.size() * 3 / 4, tension.end());
    std::nth_element(shear.begin(), shear.begin() + shear.size() * 3 / 4, shear.end());
    m.bond.normal_strength = std::max(tension[tension.size() * 3 / 4], 1e-12);
    m.bond.shear_strength = shear[shear.size() * 3 / 4];
  }
  BondBreakLog log;
  const double dt = 1e-6;
  const ContactStore before = commit_once(cl, m, dt, log);
  const law::BondStrength strength{m.bond.normal_strength, m.bond.shear_strength};
  int held = 0, broke = 0, logged = 0;
  std::vector<std::size_t> broke_at;
  for (std::size_t k = 0; k < cl.c.size(); ++k) {
    if (before.state[k] != BondState::intact) continue;
    const auto i = cl.c.a[k], j = cl.c.b[k];
    const Vec3 d = cl.p.x[j] - cl.p.x[i];
    const double dist = norm(d);
    const Vec3 n = (1.0 / dist) * d;
    const double deform =
        law::deformation_dot_nn(law::deformation_of(cl.p.radius[i], cl.p.strain[i]) +
                                    law::deformation_of(cl.p.radius[j], cl.p.strain[j]),
                                n);
    const Vec3 s_i = cl.p.radius[i] * n, s_j = -cl.p.radius[j] * n;
    law::ContactKinematics kin;
    kin.n = n;
    kin.delta_c = before.d0[k] - dist + deform;
    kin.delta_c_free =
        law::touching_distance(BondState::broken, cl.p.radius[i], cl.p.radius[j], before.d0[k]) -
        dist + deform;
    kin.v_rel = (cl.p.v[j] + cross(cl.p.w[j], s_j)) - (cl.p.v[i] + cross(cl.p.w[i], s_i));
    kin.dt = dt;
    const law::ContactParams prm = pair_contact_params(m, cl.p.mass[i], cl.p.mass[j]);
    Vec3 spring = before.f_te[k];
    const law::ContactForce f = law::bonded_contact(prm, strength, kin, spring);
    ASSERT_EQ(cl.c.state[k], f.broke ? BondState::broken : BondState::intact) << "pair " << k;
    ASSERT_EQ(cl.r.active[k] != 0, f.active) << "pair " << k;
    if (f.active) {
      ASSERT_TRUE(same_bits(f.force_i, cl.r.force[k])) << "pair " << k;
    }
    ASSERT_TRUE(same_bits(spring, cl.c.f_te[k])) << "pair " << k;
    if (f.broke) {
      ++broke;
      broke_at.push_back(k);
      if (i < cl.p.n_owned) ++logged;
    } else {
      ++held;
    }
  }
  EXPECT_GT(held, 20);
  EXPECT_GT(broke, 20);
  // Breakages in several blocks, with bonds that hold between them in the same block.
  ASSERT_GE(broke_at.size(), 2u);
  EXPECT_GT(broke_at.back() / 128, broke_at.front() / 128);
  EXPECT_EQ(log.count, logged);
  EXPECT_EQ(static_cast<int>(log.pending.size()), logged);
}

// The converged scheme's commit in two parts (provisional() at the guess's strains, then
// finish_provisional() at new ones) against the commit at the new strains: the same forces,
// moments, stresses, springs, bond states and breakages up to round-off, on a cloud where the
// strain change breaks bonds and brings unbonded pairs into and out of touch.
TEST(ContactPass, ProvisionalCommitAndCorrectionEqualTheCommitAtTheNewStrains) {
  Cloud start(8);
  std::mt19937_64 rng(9);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<Sym3> eps1(start.p.size());
  for (std::size_t i = 0; i < eps1.size(); ++i) {
    const Sym3 de{3e-2 * u(rng), 3e-2 * u(rng), 3e-2 * u(rng),
                  3e-2 * u(rng), 3e-2 * u(rng), 3e-2 * u(rng)};
    eps1[i] = start.p.strain[i] + de;
  }
  MaterialSpec m = material();
  const double dt = 1e-6;
  const PassClock clock{dt, 7, 7 * dt};
  // Strengths that the new strains make some bonds reach: the 80th percentile of the intact
  // bonds' tension and of their tangential force at the new strains.
  {
    Cloud probe(8);
    probe.p.strain = eps1;
    ContactPass pass;
    pass.configure(m);
    pass.prepare(probe.p, probe.c);
    BondBreakLog log;
    pass.compute<true, true>(probe.p, probe.c, clock, log, probe.keep());
    std::vector<double> tension, shear;
    for (std::size_t k = 0; k < probe.c.size(); ++k) {
      if (probe.c.state[k] != BondState::intact) continue;
      const Vec3 d = probe.p.x[probe.c.b[k]] - probe.p.x[probe.c.a[k]];
      const Vec3 n = (1.0 / norm(d)) * d;
      const double fn = -dot(probe.r.force[k], n);
      tension.push_back(-fn);
      shear.push_back(norm(probe.r.force[k] + fn * n));
    }
    std::sort(tension.begin(), tension.end());
    std::sort(shear.begin(), shear.end());
    m.bond.normal_strength = tension[tension.size() * 8 / 10];
    m.bond.shear_strength = shear[shear.size() * 8 / 10];
  }
  ContactPass pass;
  pass.configure(m);
  pass.prepare(start.p, start.c);

  Cloud reference(8);
  reference.p.strain = eps1;
  BondBreakLog reference_log;
  PairTally reference_tally;
  pass.compute<true, true>(reference.p, reference.c, clock, reference_log,
                           {&reference_tally, &reference.r});

  Cloud two_part(8);
  const std::vector<Sym3> eps0 = two_part.p.strain;
  const std::vector<Vec3> springs_before = two_part.c.f_te;
  pass.provisional(two_part.p, two_part.c, clock);
  EXPECT_EQ(two_part.c.f_te, springs_before);  // the previous springs are kept until the finish
  EXPECT_EQ(two_part.c.state, start.c.state);  // nothing breaks in the provisional pass
  two_part.p.strain = eps1;
  BondBreakLog log;
  PairTally tally;
  pass.finish_provisional(two_part.p, two_part.c, clock, log, eps0,
                          ContactAdjacency(two_part.p, two_part.c), {&tally, &two_part.r});
  // The provisional pass's own activity: a pass at the guess's strains, recorded.
  std::vector<std::uint8_t> active_at_guess;
  {
    Cloud guess(8);
    BondBreakLog none;
    ContactPass unbreakable;
    unbreakable.configure(material());
    unbreakable.prepare(guess.p, guess.c);
    unbreakable.compute<true, true>(guess.p, guess.c, clock, none, guess.keep());
    active_at_guess = guess.r.active;
  }

  // The paths the test is for: bonds broken by the strain change, unbonded pairs whose contact
  // starts or ends with it.
  int broke = 0, opened = 0, closed = 0;
  for (std::size_t k = 0; k < start.c.size(); ++k) {
    broke += start.c.state[k] == BondState::intact && reference.c.state[k] == BondState::broken;
    if (start.c.state[k] != BondState::intact) {
      opened += active_at_guess[k] && !reference.r.active[k];
      closed += !active_at_guess[k] && reference.r.active[k];
    }
  }
  EXPECT_GT(broke, 10);
  EXPECT_GT(opened, 0);
  EXPECT_GT(closed, 0);

  EXPECT_EQ(log.count, reference_log.count);
  ASSERT_EQ(log.pending.size(), reference_log.pending.size());
  for (std::size_t e = 0; e < log.pending.size(); ++e) {
    EXPECT_EQ(log.pending[e].id_a, reference_log.pending[e].id_a);
    EXPECT_EQ(log.pending[e].id_b, reference_log.pending[e].id_b);
    EXPECT_EQ(log.pending[e].mode, reference_log.pending[e].mode);
  }
  EXPECT_EQ(two_part.c.state, reference.c.state);
  EXPECT_EQ(two_part.r.active, reference.r.active);
  // Round-off: the sums are the provisional ones plus corrections, in another order.
  const auto near = [](const Vec3& a, const Vec3& b, double scale) {
    return norm(a - b) <= 1e-10 * scale;
  };
  double f_scale = 0, s_scale = 0;
  for (std::size_t i = 0; i < start.p.n_owned; ++i) {
    f_scale = std::max(f_scale, norm(reference.p.force[i]));
    s_scale = std::max(s_scale, std::abs(reference.p.stress[i].xx));
  }
  for (std::size_t k = 0; k < start.c.size(); ++k) {
    if (reference.r.active[k]) {  // an open pair's force is not a result (never read)
      ASSERT_TRUE(near(two_part.r.force[k], reference.r.force[k], f_scale)) << "pair " << k;
    }
    ASSERT_TRUE(near(two_part.c.f_te[k], reference.c.f_te[k], f_scale)) << "pair " << k;
    ASSERT_NEAR(two_part.r.delta_c[k], reference.r.delta_c[k], 1e-15) << "pair " << k;
  }
  // The tally of the finished commit: that of the commit at the new strains, up to round-off.
  EXPECT_EQ(tally.active, reference_tally.active);
  EXPECT_NEAR(tally.elastic_energy, reference_tally.elastic_energy,
              1e-10 * reference_tally.elastic_energy);
  const Sym3 db = tally.branch_stress - reference_tally.branch_stress;
  for (double c : {db.xx, db.yy, db.zz, db.xy, db.yz, db.xz})
    EXPECT_LE(std::abs(c), 1e-10 * std::abs(reference_tally.branch_stress.xx));
  for (std::size_t i = 0; i < start.p.n_owned; ++i) {
    ASSERT_TRUE(near(two_part.p.force[i], reference.p.force[i], f_scale)) << "particle " << i;
    ASSERT_TRUE(near(two_part.p.torque[i], reference.p.torque[i], f_scale * 1e-3))
        << "particle " << i;
    const Sym3 ds = two_part.p.stress[i] - reference.p.stress[i];
    for (double c : {ds.xx, ds.yy, ds.zz, ds.xy, ds.yz, ds.xz})
      ASSERT_LE(std::abs(c), 1e-10 * s_scale) << "particle " << i;
    ASSERT_EQ(two_part.p.n_contacts[i], reference.p.n_contacts[i]) << "particle " << i;
    ASSERT_EQ(two_part.p.n_broken[i], reference.p.n_broken[i]) << "particle " << i;
  }
}

// The tally (diagnostics, Eq. 42) is the sum over the pairs whose `a` end is owned and that
// transmit force, in store order, of the springs' energy, the count and L (x) f, each pair from
// its recorded results; and a pass that records gives the particles the bits of one that does
// not (the recording loop is a separate instantiation).
TEST(ContactPass, TheTallySumsTheOwnedActivePairsAndRecordingChangesNoBit) {
  const MaterialSpec m = material();
  Cloud plain(11), recorded(11);
  ContactPass pass;
  pass.configure(m);
  pass.prepare(plain.p, plain.c);
  BondBreakLog log_plain, log_recorded;
  const PassClock clock{1e-6, 1, 1e-6};
  pass.compute<true, true>(plain.p, plain.c, clock, log_plain);
  PairTally tally;
  tally.active = 99;  // overwritten, not added to
  pass.compute<true, true>(recorded.p, recorded.c, clock, log_recorded, {&tally, &recorded.r});
  for (std::size_t i = 0; i < plain.p.n_owned; ++i) {
    ASSERT_TRUE(same_bits(plain.p.force[i], recorded.p.force[i])) << "particle " << i;
    ASSERT_TRUE(same_bits(plain.p.torque[i], recorded.p.torque[i])) << "particle " << i;
    ASSERT_TRUE(same_bits(plain.p.stress[i], recorded.p.stress[i])) << "particle " << i;
  }
  EXPECT_EQ(plain.c.f_te, recorded.c.f_te);
  EXPECT_EQ(plain.c.state, recorded.c.state);

  const law::ContactParams stiffness{m.kn, m.kn * m.kt_over_kn, 0, 0, 0};
  double energy = 0, active = 0, ghost_owned_skipped = 0;
  Sym3 branch;
  const ContactStore& c = recorded.c;
  const ParticleStore& p = recorded.p;
  for (std::size_t k = 0; k < c.size(); ++k) {
    if (!recorded.r.active[k]) continue;
    if (c.a[k] >= p.n_owned) {
      ++ghost_owned_skipped;
      continue;
    }
    energy += law::contact_elastic_energy(stiffness, recorded.r.delta_c[k], c.f_te[k]);
    active += 1;
    branch += sym_outer(p.x[c.b[k]] - p.x[c.a[k]], recorded.r.force[k]);
  }
  EXPECT_GT(active, 100);
  EXPECT_GT(ghost_owned_skipped, 0) << "the cloud has active pairs that another rank counts";
  EXPECT_EQ(tally.active, active);
  EXPECT_TRUE(same_bits(tally.elastic_energy, energy));
  EXPECT_TRUE(same_bits(tally.branch_stress, branch));
  EXPECT_GT(energy, 0);
}

}  // namespace
}  // namespace ddem
