#pragma once
// Stateless laws of the deformable part of DDEM (paper Section 3, docs/physics.md corrections).
#include "ddem/core/vec3.hpp"

namespace ddem::law {

/// Isotropic linear elasticity of a particle (Eq. 26).
struct ParticleElasticity {
  double E = 0;   ///< particle Young's modulus E_p, Pa
  double nu = 0;  ///< particle Poisson's ratio nu_p, -, in (-1, 0.5)
};

/// One contact's contribution to the particle stress sum of Eq. 22, before division by V_p:
/// the symmetric part of s (x) f, with s the arm from the centre to the contact point (m) and
/// f the contact force on the particle (N). Compression comes out negative.
inline Sym3 stress_contribution(const Vec3& s, const Vec3& f) { return sym_outer(s, f); }

/// Uniform particle strain from its average stress, Eq. 24-26, tensor shear components:
/// eps_xx = (s_xx - nu (s_yy + s_zz)) / E, eps_xy = (1 + nu) s_xy / E.
inline Sym3 strain_from_stress(const Sym3& s, const ParticleElasticity& m) {
  const double inv_e = 1.0 / m.E;
  const double shear = (1.0 + m.nu) * inv_e;
  return {(s.xx - m.nu * (s.yy + s.zz)) * inv_e,
          (s.yy - m.nu * (s.xx + s.zz)) * inv_e,
          (s.zz - m.nu * (s.xx + s.yy)) * inv_e,
          shear * s.xy,
          shear * s.yz,
          shear * s.xz};
}

/// The inverse of strain_from_stress: sigma = E / (1 + nu) (eps + nu / (1 - 2 nu) tr(eps) I),
/// tensor shear components (sigma_xy = E / (1 + nu) eps_xy), Pa.
inline Sym3 stress_from_strain(const Sym3& e, const ParticleElasticity& m) {
  const double two_g = m.E / (1.0 + m.nu);
  const double lambda_tr = two_g * m.nu / (1.0 - 2.0 * m.nu) * (e.xx + e.yy + e.zz);
  return {two_g * e.xx + lambda_tr,
          two_g * e.yy + lambda_tr,
          two_g * e.zz + lambda_tr,
          two_g * e.xy,
          two_g * e.yz,
          two_g * e.xz};
}

/// Deformed overlap of two particles, Eq. 29-31 with the sign corrected (docs/physics.md):
/// delta_c = delta + rho_i (n.eps_i.n) + rho_j (n.eps_j.n). The contact points are taken on the
/// undeformed spheres at rho along n (the paper's choice, which Appendix A relies on), so
/// u_c^i.n_i = rho_i n.eps_i.n. An expanding particle increases the overlap.
inline double deformed_overlap(double delta, const Vec3& n, double rho_i, const Sym3& eps_i,
                               double rho_j, const Sym3& eps_j) {
  return delta + rho_i * normal_component(eps_i, n) + rho_j * normal_component(eps_j, n);
}

/// rho eps with doubled shear components: deformed_overlap() equals
/// delta + (deformation_i + deformation_j) : (n n) with the plain 6-term sum of
/// deformation_dot_nn(), which is how the contact kernel evaluates it.
inline Sym3 deformation_of(double rho, const Sym3& eps) {
  return {rho * eps.xx,       rho * eps.yy,       rho * eps.zz,
          2.0 * rho * eps.xy, 2.0 * rho * eps.yz, 2.0 * rho * eps.xz};
}

/// d : (n n) for a tensor from deformation_of() (shear terms already doubled), m.
inline double deformation_dot_nn(const Sym3& d, const Vec3& n) {
  return d.xx * (n.x * n.x) + d.yy * (n.y * n.y) + d.zz * (n.z * n.z) + d.xy * (n.x * n.y) +
         d.yz * (n.y * n.z) + d.xz * (n.x * n.z);
}

/// Deformed overlap of a particle with a rigid wall whose normal is n (either orientation).
inline double deformed_wall_overlap(double delta, const Vec3& n, double rho, const Sym3& eps) {
  return delta + rho * normal_component(eps, n);
}

/// Elastic strain energy stored in a uniformly strained particle: 0.5 V sigma:eps, J.
inline double particle_strain_energy(double volume, const Sym3& stress, const Sym3& strain) {
  return 0.5 * volume * ddot(stress, strain);
}

}  // namespace ddem::law
