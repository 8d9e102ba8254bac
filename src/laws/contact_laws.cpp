#include "ddem/laws/contact_laws.hpp"

namespace ddem::law {

namespace {

// Normal force scalar, compression positive: elastic k_n delta_c plus a dashpot that resists
// approach (v_rn < 0 adds compression).
inline double normal_force(const ContactParams& p, double delta_c, double v_rn, double& elastic) {
  elastic = p.kn * delta_c;
  return elastic - p.cn * v_rn;
}

// Coulomb-limited tangential force from the trial spring (already rotated and incremented).
ContactForce frictional_from_trial(const ContactParams& p, const ContactKinematics& k,
                                   const Vec3& v_rt, Vec3& f_te) {
  ContactForce out;
  if (k.delta_c <= 0.0) {
    f_te = {};
    return out;
  }
  out.active = true;
  const double v_rn = dot(k.v_rel, k.n);
  out.fn = normal_force(p, k.delta_c, v_rn, out.fn_elastic);
  const double limit = p.mu * (out.fn > 0.0 ? out.fn : 0.0);
  Vec3 f_t = f_te + p.ct * v_rt;
  const double ft_mag = norm(f_t);
  if (ft_mag > limit) {
    // Sliding: the spring is set to the friction limit along the trial direction; the dashpot
    // does not act on top of the Coulomb force.
    const double fte_mag = norm(f_te);
    f_te = fte_mag > 0.0 ? (limit / fte_mag) * f_te : Vec3{};
    f_t = f_te;
    out.sliding = true;
  }
  out.force_i = f_t - out.fn * k.n;
  return out;
}

}  // namespace

ContactForce bonded_contact(const ContactParams& p, const BondStrength& s, const ContactKinematics& k,
                            Vec3& f_te) {
  const Vec3 v_rt = tangential_part(k.v_rel, k.n);
  f_te = rotate_to_contact_plane(f_te, k.n) + (p.kt * k.dt) * v_rt;

  ContactForce out;
  out.active = true;
  const double v_rn = dot(k.v_rel, k.n);
  out.fn = normal_force(p, k.delta_c, v_rn, out.fn_elastic);
  const Vec3 f_t = f_te + p.ct * v_rt;
  const bool tensile_failure = -out.fn >= s.normal;
  const bool shear_failure = norm(f_t) >= s.shear;
  if (tensile_failure || shear_failure) {
    ContactKinematics free = k;
    free.delta_c = k.delta_c_free;
    out = frictional_from_trial(p, free, v_rt, f_te);
    out.broke = true;
    return out;
  }
  out.force_i = f_t - out.fn * k.n;
  return out;
}

ContactForce frictional_contact(const ContactParams& p, const ContactKinematics& k, Vec3& f_te) {
  if (k.delta_c <= 0.0) {
    f_te = {};
    return {};
  }
  const Vec3 v_rt = tangential_part(k.v_rel, k.n);
  f_te = rotate_to_contact_plane(f_te, k.n) + (p.kt * k.dt) * v_rt;
  return frictional_from_trial(p, k, v_rt, f_te);
}

}  // namespace ddem::law
