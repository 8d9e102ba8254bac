#include "ddem/solver/contact_pass.hpp"

#include "ddem/laws/deformation.hpp"
#include "ddem/solver/start_checks.hpp"

namespace ddem {

void ContactPass::configure(const MaterialSpec& m) {
  material_ = m;
  kn_ = m.kn;
  kt_ = m.kn * m.kt_over_kn;
  mu_ = m.friction;
  xi_n_ = m.xi_n;
  xi_t_ = m.xi_t;
  strength_ = {m.bond.normal_strength, m.bond.shear_strength};
}

law::ContactParams ContactPass::pair_params(const ParticleStore& p, std::size_t i,
                                            std::size_t j) const {
  return pair_contact_params(material_, p.mass[i], p.mass[j]);
}

void ContactPass::prepare(const ParticleStore& p, const ContactStore& c) {
  normal_.assign(c.size(), Vec3{});
  cn_.resize(c.size());
  ct_.resize(c.size());
  for (std::size_t k = 0; k < c.size(); ++k) {
    const law::ContactParams prm = pair_params(p, c.a[k], c.b[k]);
    cn_[k] = prm.cn;
    ct_[k] = prm.ct;
  }
}

template <bool Deformable, bool Commit>
void ContactPass::compute(ParticleStore& p, ContactStore& c, const PassClock& clock,
                          BondBreakLog& log) {
  const double kn = kn_, kt = kt_, mu = mu_;
  for (std::size_t k = 0; k < c.size(); ++k) {
    const std::uint32_t i = c.a[k], j = c.b[k];
    const Vec3 d = p.x[j] - p.x[i];
    const double dist = norm(d);
    const Vec3 n = (1.0 / dist) * d;
    normal_[k] = n;
    const double ri = p.radius[i], rj = p.radius[j];
    double deform = 0.0;  // Eq. 29-30: rho_i n.eps_i.n + rho_j n.eps_j.n
    if constexpr (Deformable)
      deform = law::deformation_dot_nn(p.deformation[i] + p.deformation[j], n);
    // Deformed overlap from touching (for broken bonds: from d0 if shorter).
    const double touch = law::touching_distance(c.state[k], ri, rj, c.d0[k]);
    const double delta_free = touch - dist + deform;
    const bool bonded = c.state[k] == BondState::intact;
    // Frozen topology in trials: unbonded pairs keep the contact state of the solve's start.
    const bool frozen_touching = !Commit && !bonded && frozen_[k];
    if (!Commit && !bonded && !frozen_touching) {
      c.active[k] = 0;
      c.delta_c[k] = delta_free;
      continue;
    }
    if (!bonded && delta_free <= 0.0 && !frozen_touching) {  // open pair: no law call
      c.active[k] = 0;
      if constexpr (Commit) c.f_te[k] = {};
      c.delta_c[k] = delta_free;
      continue;
    }
    const Vec3 s_i = ri * n, s_j = -rj * n;
    law::ContactKinematics kin;
    kin.n = n;
    kin.delta_c = bonded ? c.d0[k] - dist + deform : delta_free;
    kin.delta_c_free = delta_free;
    kin.v_rel = (p.v[j] + cross(p.w[j], s_j)) - (p.v[i] + cross(p.w[i], s_i));
    kin.dt = clock.dt;
    kin.frozen_in_contact = frozen_touching;
    const law::ContactParams prm{kn, kt, cn_[k], ct_[k], mu};
    Vec3 trial_spring = c.f_te[k];
    Vec3& spring = Commit ? c.f_te[k] : trial_spring;
    const law::ContactForce f =
        bonded ? law::bonded_contact(prm, Commit ? strength_ : law::BondStrength{}, kin, spring)
               : law::frictional_contact(prm, kin, spring);
    if (Commit && f.broke) {
      c.state[k] = BondState::broken;
      if (i < p.n_owned) {  // the owner of `a` (the lower id) records the event
        ++log.count;
        ++p.n_broken[i];
        log.pending.push_back({clock.step, clock.time, c.gid_a[k], c.gid_b[k], p.x[i] + ri * n, n,
                               f.failure_fn, f.failure_ft, f.failure});
      }
      if (j < p.n_owned) ++p.n_broken[j];
    }
    c.force[k] = f.force_i;
    c.active[k] = f.active ? 1 : 0;
    c.delta_c[k] = f.broke ? delta_free : kin.delta_c;
  }
}

template void ContactPass::compute<true, true>(ParticleStore&, ContactStore&, const PassClock&,
                                               BondBreakLog&);
template void ContactPass::compute<false, true>(ParticleStore&, ContactStore&, const PassClock&,
                                                BondBreakLog&);
template void ContactPass::compute<true, false>(ParticleStore&, ContactStore&, const PassClock&,
                                                BondBreakLog&);

void ContactPass::gather(ParticleStore& p, const ContactStore& c) const {
  for (std::size_t i = 0; i < p.n_owned; ++i) {
    Vec3 f, t;
    Sym3 s;
    std::int32_t n_active = 0;
    const double rho = p.radius[i];
    for (auto e = c.adj_offset[i]; e < c.adj_offset[i + 1]; ++e) {
      const std::uint32_t k = c.adj_contact[e];
      if (!c.active[k]) continue;
      const bool is_a = c.adj_is_a[e];
      const Vec3 fk = is_a ? c.force[k] : -c.force[k];
      const Vec3 arm = (is_a ? rho : -rho) * normal_[k];
      f += fk;
      t += cross(arm, fk);
      s += law::stress_contribution(arm, fk);
      ++n_active;
    }
    p.force[i] = f;
    p.torque[i] = t;
    p.stress[i] = (1.0 / sphere_volume(rho)) * s;
    p.n_contacts[i] = n_active;
  }
}

void ContactPass::gather_stress(ParticleStore& p, const ContactStore& c) const {
  for (std::size_t i = 0; i < p.n_owned; ++i) {
    Sym3 s;
    const double rho = p.radius[i];
    for (auto e = c.adj_offset[i]; e < c.adj_offset[i + 1]; ++e) {
      const std::uint32_t k = c.adj_contact[e];
      if (!c.active[k]) continue;
      // arm (x) f is the same for both ends' signs: (-arm) (x) (-f).
      s += law::stress_contribution(rho * normal_[k], c.force[k]);
    }
    p.stress[i] = (1.0 / sphere_volume(rho)) * s;
  }
}

void ContactPass::freeze(const ParticleStore& p, const ContactStore& c, bool deformable) {
  frozen_.assign(c.size(), 0);
  normal_.resize(c.size());
  for (std::size_t k = 0; k < c.size(); ++k) {
    const auto i = c.a[k], j = c.b[k];
    const Vec3 d = p.x[j] - p.x[i];
    const double dist = norm(d);
    const Vec3 n = (1.0 / dist) * d;
    normal_[k] = n;
    const double deform =
        deformable ? law::deformation_dot_nn(p.deformation[i] + p.deformation[j], n) : 0.0;
    const double touch = law::touching_distance(c.state[k], p.radius[i], p.radius[j], c.d0[k]);
    frozen_[k] = touch - dist + deform > 0.0 ? 1 : 0;
  }
}

}  // namespace ddem
