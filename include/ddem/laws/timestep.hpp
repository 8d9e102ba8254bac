#pragma once
// Critical time step of the explicit central-difference scheme with contact damping.
#include <cmath>

namespace ddem {

/// Stable step of central differences for a mode of circular frequency omega (rad/s) and
/// damping ratio zeta: dt <= (2 / omega) (sqrt(1 + zeta^2) - zeta) (docs/physics.md).
inline double critical_step(double omega, double zeta) {
  if (omega <= 0) return INFINITY;
  return 2.0 / omega * (std::sqrt(1.0 + zeta * zeta) - zeta);
}

/// Accumulates an upper bound of the highest eigenfrequency of the contact network by the
/// element eigenvalue bound (Irons): lambda_max(K, M) <= max over elements of the element's
/// lambda_max when each particle's mass and inertia are shared equally among its n_c elements.
/// A contact element joins two particles by a normal spring k_n and a tangential spring k_t at
/// the contact points; sharing gives mass m/n_c, and the tangential spring sees the compliance
/// 1/m + rho^2/J = 3.5/m of a sphere's contact point. Contact damping is proportional to each
/// element's stiffness (c = beta k), so a mode's damping ratio is at most beta_max omega / 2.
class CriticalStepBound {
 public:
  /// Particle-particle element; nc_* are the particles' element counts (>= 1), m_* masses (kg).
  void add_pair(double kn, double kt, double cn, double ct, double m_a, int nc_a, double m_b,
                int nc_b) {
    const double flex = nc_a / m_a + nc_b / m_b;
    add(kn * flex, cn, kn);
    add(3.5 * kt * flex, ct, kt);
  }
  /// Particle-wall element (the wall is rigid and infinitely heavy).
  void add_wall(double kn, double kt, double cn, double ct, double m, int nc) {
    add(kn * nc / m, cn, kn);
    add(3.5 * kt * nc / m, ct, kt);
  }
  double omega_max() const { return std::sqrt(lambda_max_); }
  double zeta_max() const { return 0.5 * beta_max_ * omega_max(); }
  /// Critical step with damping; infinity when there is no element.
  double critical() const { return critical_step(omega_max(), zeta_max()); }
  double critical_undamped() const { return critical_step(omega_max(), 0.0); }
  /// Combines bounds gathered on several ranks (the caller reduces these two numbers).
  double lambda_max() const { return lambda_max_; }
  double beta_max() const { return beta_max_; }
  void merge(double lambda_max, double beta_max) {
    if (lambda_max > lambda_max_) lambda_max_ = lambda_max;
    if (beta_max > beta_max_) beta_max_ = beta_max;
  }

 private:
  void add(double lambda, double c, double k) {
    if (k <= 0) return;
    if (lambda > lambda_max_) lambda_max_ = lambda;
    if (c / k > beta_max_) beta_max_ = c / k;
  }
  double lambda_max_ = 0;
  double beta_max_ = 0;
};

}  // namespace ddem
