#pragma once
// Stateless contact laws of the standard DEM part (paper Section 2.2, docs/physics.md conventions).
//
// Conventions: the normal n points from particle i to particle j; the overlap delta is positive
// for interpenetration; normal force scalars are positive in compression; the force vector a law
// returns is the force on particle i (particle j receives its negative). The relative velocity is
// that of j's contact point with respect to i's, so v_rn = v_rel.n > 0 means separation.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>

#include "ddem/core/bond_state.hpp"
#include "ddem/core/vec3.hpp"

namespace ddem::law {

/// Stiffness, damping and friction of one contact.
struct ContactParams {
  double kn = 0;  ///< normal stiffness k_n, N/m (Eq. 11)
  double kt = 0;  ///< tangential stiffness k_t, N/m (Eq. 14)
  double cn = 0;  ///< normal damping coefficient c_n, N s/m (Eq. 15, 17)
  double ct = 0;  ///< tangential damping coefficient c_t, N s/m (Eq. 16, 18)
  double mu = 0;  ///< Coulomb friction coefficient once unbonded, -
};

/// Strength of an intact bond (Eq. 20-21), N. Infinity means unbreakable.
struct BondStrength {
  double normal = std::numeric_limits<double>::infinity();  ///< phi_n, tensile
  double shear = std::numeric_limits<double>::infinity();   ///< phi_t
};

/// Critical damping of two masses joined by a spring, Eq. 19: 2 sqrt(m_i m_j k / (m_i + m_j)).
inline double critical_damping(double mi, double mj, double k) {
  return 2.0 * std::sqrt(mi * mj * k / (mi + mj));
}

/// sqrt(m_i m_j / (m_i + m_j)), kg^1/2: what Eq. 19's damping of a pair takes from its masses.
inline double damping_mass_root(double mi, double mj) { return std::sqrt(mi * mj / (mi + mj)); }

/// xi 2 sqrt(k), N s/m per kg^1/2: what Eq. 19's damping of a pair takes from the material.
inline double damping_unit(double xi, double k) { return xi * (2.0 * std::sqrt(k)); }

/// A pair's damping coefficient xi 2 sqrt(k m_i m_j / (m_i + m_j)) (Eq. 19) as
/// damping_unit * damping_mass_root: the contact pass keeps only the mass root per pair and
/// forms both coefficients with one product each, to these bits.
inline double damping_coefficient(double xi, double k, double mass_root) {
  return damping_unit(xi, k) * mass_root;
}

/// Critical damping of a mass on a spring against a rigid wall: 2 sqrt(m k) (Eq. 19 with m_j ->
/// inf).
inline double critical_damping_wall(double m, double k) { return 2.0 * std::sqrt(m * k); }

using ddem::BondState;  // core/bond_state.hpp

/// Kinematic input of one contact law evaluation.
struct ContactKinematics {
  Vec3 n;              ///< unit normal, i -> j
  double delta_c = 0;  ///< deformed overlap (Eq. 29-31 corrected), m; > 0 compression
  /// Deformed overlap measured from touching spheres (rho_i + rho_j - distance + deformation);
  /// equals delta_c for unbonded pairs, and replaces it once a bond with another reference
  /// distance breaks.
  double delta_c_free = 0;
  Vec3 v_rel;  ///< velocity of j's contact point relative to i's, m/s
  /// Frozen topology (trial evaluations of the converged scheme): an unbonded contact that was
  /// touching when the solve started stays in contact, its linear spring continuing into
  /// tension, so that the map being solved is smooth. Never set in a committed evaluation.
  bool frozen_in_contact = false;
  double dt = 0;  ///< time step, s
};

/// What a law evaluation produced.
struct ContactForce {
  Vec3 force_i;           ///< total contact force on i, N (j gets -force_i)
  double fn = 0;          ///< total normal force, compression positive, N (Eq. 9)
  double fn_elastic = 0;  ///< k_n delta_c, N (Eq. 31)
  bool active = false;    ///< the contact transmits force this step
  bool broke = false;     ///< an intact bond failed this step (Eq. 20-21)
  bool sliding = false;   ///< the Coulomb limit was reached
  /// When `broke`: 1 tensile (Eq. 20), 2 shear (Eq. 21), 3 both; with the bond's normal force
  /// (compression positive) and tangential force magnitude that failed it, N.
  std::uint8_t failure = 0;
  double failure_fn = 0, failure_ft = 0;
};

/// Rotates the tangential spring force of the previous step into the current contact plane
/// (Eq. 13): the normal component is removed and the magnitude restored, which is the rotation
/// taking the old plane to the new one to first order in the (small) per-step rotation. A zero
/// spring, or one along n, gives zero. Written without branches (the denominator is chosen, not
/// branched on) so that a loop over many contacts vectorises.
inline Vec3 rotate_to_contact_plane(const Vec3& f_old, const Vec3& n) {
  const double mag2 = norm2(f_old);
  const Vec3 f = f_old - dot(f_old, n) * n;
  const double new2 = norm2(f);
  const double scale = new2 > 0.0 ? std::sqrt(mag2 / (new2 > 0.0 ? new2 : 1.0)) : 0.0;
  return scale * f;
}

/// Tangential part of the relative velocity.
inline Vec3 tangential_part(const Vec3& v, const Vec3& n) { return v - dot(v, n) * n; }

namespace detail {

// Normal force scalar, compression positive: elastic k_n delta_c plus a dashpot that resists
// approach (v_rn < 0 adds compression).
inline double normal_force(const ContactParams& p, double delta_c, double v_rn, double& elastic) {
  elastic = p.kn * delta_c;
  return elastic - p.cn * v_rn;
}

// Coulomb-limited tangential force from the trial spring (already rotated and incremented).
inline ContactForce frictional_from_trial(const ContactParams& p, const ContactKinematics& k,
                                          const Vec3& v_rt, Vec3& f_te) {
  ContactForce out;
  if (k.delta_c <= 0.0 && !k.frozen_in_contact) {
    f_te = {};
    return out;
  }
  out.active = true;
  const double v_rn = dot(k.v_rel, k.n);
  out.fn = detail::normal_force(p, k.delta_c, v_rn, out.fn_elastic);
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

}  // namespace detail

/// Which of the bond's limits the total forces reach (Eq. 20-21): 1 tensile (the normal force
/// fn, compression positive, at -phi_n), 2 shear (|f_t| at phi_t), 3 both, 0 none. As a double
/// so that a loop over many bonds vectorises (a narrow integer result stops GCC's vectoriser).
inline double bond_failure_code(const BondStrength& s, double fn, const Vec3& f_t) {
  const double tensile = -fn >= s.normal ? 1.0 : 0.0;
  const double shear = norm2(f_t) >= s.shear * s.shear ? 2.0 : 0.0;  // inf * inf stays inf
  return tensile + shear;
}

/// bond_failure_code() as a small integer.
inline std::uint8_t bond_failure(const BondStrength& s, double fn, const Vec3& f_t) {
  return static_cast<std::uint8_t>(bond_failure_code(s, fn, f_t));
}

/// Intact bond: linear normal spring in tension and compression (Eq. 11, 31), incremental
/// tangential spring (Eq. 13-14), Kelvin-Voigt damping (Eq. 15-16). Breaks when the tensile normal
/// force reaches phi_n or the tangential force magnitude reaches phi_t (Eq. 20-21, total forces
/// of Eq. 9-10); a bond that breaks is evaluated as a frictional contact in the same step.
/// `f_te` is the tangential spring force on i carried between steps (in/out).
/// bonded_contact_rotated: the same with the spring already rotated into the current plane
/// (rotate_to_contact_plane), for kernels that rotate many springs in a separate loop.
inline ContactForce bonded_contact_rotated(const ContactParams& p, const BondStrength& s,
                                           const ContactKinematics& k, Vec3& f_te) {
  const Vec3 v_rt = tangential_part(k.v_rel, k.n);
  f_te = f_te + (p.kt * k.dt) * v_rt;

  ContactForce out;
  out.active = true;
  const double v_rn = dot(k.v_rel, k.n);
  out.fn = detail::normal_force(p, k.delta_c, v_rn, out.fn_elastic);
  const Vec3 f_t = f_te + p.ct * v_rt;
  if (const std::uint8_t failure = bond_failure(s, out.fn, f_t)) {
    const double fn_bond = out.fn, ft_bond = norm(f_t);
    ContactKinematics free = k;
    free.delta_c = k.delta_c_free;
    out = detail::frictional_from_trial(p, free, v_rt, f_te);
    out.broke = true;
    out.failure = failure;
    out.failure_fn = fn_bond;
    out.failure_ft = ft_bond;
    return out;
  }
  out.force_i = f_t - out.fn * k.n;
  return out;
}

inline ContactForce bonded_contact(const ContactParams& p, const BondStrength& s,
                                   const ContactKinematics& k, Vec3& f_te) {
  f_te = rotate_to_contact_plane(f_te, k.n);
  return bonded_contact_rotated(p, s, k, f_te);
}

/// Centre distance at which a pair starts to touch, m: rho_i + rho_j, or for a broken bond its
/// reference distance d0 if shorter. A bond made between overlapping spheres (a compacted
/// packing) leaves a pair that touches at d0 once it breaks: the initial overlap was the
/// packing's, not a load, and counting it would release it as a repulsive kick.
inline double touching_distance(BondState state, double rho_i, double rho_j, double d0) {
  return state == BondState::none ? rho_i + rho_j : std::min(rho_i + rho_j, d0);
}

/// Unbonded (never bonded or broken) contact: exists while delta_c > 0; elastic normal force
/// compression only; viscous normal part not clipped (this keeps the linear spring-dashpot
/// restitution e = exp(-pi xi / sqrt(1 - xi^2)) exact); tangential spring capped by Coulomb
/// friction |f_t| <= mu max(f_n, 0), with tangential damping off while sliding. The spring is
/// reset when the contact opens. frictional_contact_rotated: the same with the spring already
/// rotated into the current plane (rotate_to_contact_plane).
inline ContactForce frictional_contact_rotated(const ContactParams& p, const ContactKinematics& k,
                                               Vec3& f_te) {
  if (k.delta_c <= 0.0 && !k.frozen_in_contact) {
    f_te = {};
    return {};
  }
  const Vec3 v_rt = tangential_part(k.v_rel, k.n);
  f_te = f_te + (p.kt * k.dt) * v_rt;
  return detail::frictional_from_trial(p, k, v_rt, f_te);
}

inline ContactForce frictional_contact(const ContactParams& p, const ContactKinematics& k,
                                       Vec3& f_te) {
  f_te = rotate_to_contact_plane(f_te, k.n);  // reset below if the contact is open
  return frictional_contact_rotated(p, k, f_te);
}

/// Elastic energy stored in a contact: 0.5 k_n delta_c^2 + 0.5 |f_te|^2 / k_t, J.
inline double contact_elastic_energy(const ContactParams& p, double delta_c, const Vec3& f_te) {
  double e = 0.5 * p.kn * delta_c * delta_c;
  if (p.kt > 0) e += 0.5 * norm2(f_te) / p.kt;
  return e;
}

/// Cundall non-viscous damping (Eq. 6-7): -alpha |resultant| v/|v|; zero for zero velocity.
inline Vec3 nonviscous_damping(double alpha, const Vec3& resultant, const Vec3& velocity) {
  const double vn = norm(velocity);
  if (alpha == 0.0 || vn == 0.0) return {};
  return (-alpha * norm(resultant) / vn) * velocity;
}

}  // namespace ddem::law
