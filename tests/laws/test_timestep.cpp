// Critical time step of central differences with contact damping (docs/physics.md, "Critical
// time step with contact damping"): the closed-form step, the element eigenvalue bound against
// exact eigenvalues of a pair and of a 1D chain (Eigen), and the damped bound against the exact
// damped limit of the pair.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <complex>
#include <random>
#include <vector>

#include "ddem/laws/contact_laws.hpp"
#include "ddem/laws/timestep.hpp"

namespace ddem {
namespace {

// Spectral radius of the amplification matrix of the explicit central-difference scheme
//   v^{n+1/2} = v^{n-1/2} + h (-omega^2 x^n - 2 zeta omega v^{n-1/2}),  x^{n+1} = x^n + h v^{n+1/2}
// for one damped mode: an independent check of the closed-form stability limit.
double amplification_radius(double omega, double zeta, double h) {
  Eigen::Matrix2d A;
  const double c = 1.0 - 2.0 * zeta * omega * h;
  A << 1.0 - h * h * omega * omega, h * c, -h * omega * omega, c;
  return A.eigenvalues().cwiseAbs().maxCoeff();
}

// Undamped: 2 / omega (central differences).
TEST(CriticalStep, Undamped) {
  EXPECT_DOUBLE_EQ(critical_step(1e6, 0.0), 2e-6);
  EXPECT_DOUBLE_EQ(critical_step(4.0, 0.0), 0.5);
  EXPECT_TRUE(std::isinf(critical_step(0.0, 0.3)));
}

// Damped: (2 / omega)(sqrt(1 + zeta^2) - zeta) (docs/physics.md); e.g. zeta = 0.75 gives 1/omega.
TEST(CriticalStep, DampedClosedForm) {
  EXPECT_NEAR(critical_step(2.0, 0.75), 0.5, 1e-15);
  for (double zeta : {0.1, 1.3, 3.0}) {
    const double omega = 3.7e5;
    const double expected = 2.0 / omega * (std::sqrt(1 + zeta * zeta) - zeta);
    EXPECT_NEAR(critical_step(omega, zeta), expected, 1e-14 * expected) << zeta;
  }
}

// The closed form is the true stability limit of the scheme: spectral radius <= 1 just below,
// > 1 just above (independent 2x2 eigenvalue computation).
TEST(CriticalStep, MatchesAmplificationMatrix) {
  for (double zeta : {0.0, 0.2, 1.3}) {
    const double omega = 2.0e5;
    const double h = critical_step(omega, zeta);
    EXPECT_LE(amplification_radius(omega, zeta, 0.999 * h), 1.0 + 1e-9) << zeta;
    EXPECT_GT(amplification_radius(omega, zeta, 1.001 * h), 1.0 + 1e-6) << zeta;
  }
}

// Pair of equal masses m, one element each (nc = 1): the pair's normal mode has
// omega^2 = k_n (1/m + 1/m) and the tangential one 3.5 k_t (2/m); the bound is their max.
TEST(CriticalStepBound, SinglePairExact) {
  const double m = 4.1e-5, kn = 1e8;
  for (double kt : {0.0, 0.1e8, 0.5e8}) {
    CriticalStepBound b;
    b.add_pair(kn, kt, 0, 0, m, 1, m, 1);
    const double expected = std::max(kn, 3.5 * kt) * 2.0 / m;
    EXPECT_NEAR(b.omega_max() * b.omega_max(), expected, 1e-13 * expected) << kt;
    EXPECT_NEAR(b.lambda_max(), expected, 1e-13 * expected) << kt;
    EXPECT_DOUBLE_EQ(b.critical_undamped(), 2.0 / std::sqrt(b.lambda_max()));
  }
  CriticalStepBound empty;
  EXPECT_TRUE(std::isinf(empty.critical()));
}

// Wall element: omega^2 = k_n nc / m (wall infinitely heavy).
TEST(CriticalStepBound, WallElement) {
  CriticalStepBound b;
  b.add_wall(1e7, 0.0, 0.0, 0.0, 2e-5, 1);
  EXPECT_NEAR(b.lambda_max(), 1e7 / 2e-5, 1e-3);
}

// Largest eigenvalue of M^-1/2 K M^-1/2 for a free 1D chain of normal springs.
double chain_lambda_max(const std::vector<double>& m, const std::vector<double>& k) {
  const int n = static_cast<int>(m.size());
  Eigen::MatrixXd K = Eigen::MatrixXd::Zero(n, n);
  for (int e = 0; e + 1 < n; ++e) {
    K(e, e) += k[e];
    K(e + 1, e + 1) += k[e];
    K(e, e + 1) -= k[e];
    K(e + 1, e) -= k[e];
  }
  Eigen::VectorXd s(n);
  for (int i = 0; i < n; ++i) s(i) = 1.0 / std::sqrt(m[i]);
  const Eigen::MatrixXd A = s.asDiagonal() * K * s.asDiagonal();
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(A, Eigen::EigenvaluesOnly);
  return es.eigenvalues().maxCoeff();
}

CriticalStepBound chain_bound(const std::vector<double>& m, const std::vector<double>& k) {
  const int n = static_cast<int>(m.size());
  auto nc = [&](int i) { return (i == 0 || i == n - 1) ? 1 : 2; };
  CriticalStepBound b;
  for (int e = 0; e + 1 < n; ++e) b.add_pair(k[e], 0.0, 0, 0, m[e], nc(e), m[e + 1], nc(e + 1));
  return b;
}

// Long uniform chain (N = 200): exact lambda_max = (4k/m) cos^2(pi / 2N) (checked too); the bound
// 4k/m is above it and within a factor 1.05 (in omega and in lambda).
TEST(CriticalStepBound, UniformChainBoundIsTight) {
  const int n = 200;
  const double mass = 4.1e-5, kn = 1e8;
  const std::vector<double> m(n, mass), k(n - 1, kn);
  const double exact = chain_lambda_max(m, k);
  const double pi = std::acos(-1.0);
  EXPECT_NEAR(exact, 4 * kn / mass * std::pow(std::cos(pi / (2 * n)), 2), 1e-9 * exact);
  const CriticalStepBound b = chain_bound(m, k);
  EXPECT_GE(b.lambda_max(), exact);
  EXPECT_LE(b.lambda_max(), 1.05 * exact);
  EXPECT_LE(b.omega_max(), 1.05 * std::sqrt(exact));
  EXPECT_LE(b.critical_undamped(), 2.0 / std::sqrt(exact));
}

// Polydisperse chains (random masses and stiffnesses, fixed seed): the bound is never below the
// true largest eigenvalue (Irons' element bound), for short and long chains.
TEST(CriticalStepBound, RandomChainsBoundIsUpperBound) {
  std::mt19937 gen(12345);
  std::uniform_real_distribution<double> um(0.2e-5, 8e-5), uk(0.3e8, 3e8);
  for (int n : {2, 3, 5, 17, 120}) {
    for (int trial = 0; trial < 5; ++trial) {
      std::vector<double> m(n), k(n - 1);
      for (auto& v : m) v = um(gen);
      for (auto& v : k) v = uk(gen);
      const double exact = chain_lambda_max(m, k);
      EXPECT_GE(chain_bound(m, k).lambda_max(), exact * (1 - 1e-12)) << n << " " << trial;
    }
  }
}

// Damping proportional to stiffness: zeta_max = beta_max omega_max / 2 with beta = c / k; for the
// pair with c_n = xi c_cr (Eq. 17, 19) the bound's zeta is exactly xi and the damped step equals
// the exact damped limit of the pair's normal mode (omega^2 = 2 k_n / m, zeta = xi).
TEST(CriticalStepBound, DampedPairNormalOnly) {
  const double m = 4.1e-5, kn = 1e8, xi = 1.3;
  const double cn = xi * law::critical_damping(m, m, kn);
  CriticalStepBound b;
  b.add_pair(kn, 0.0, cn, 0.0, m, 1, m, 1);
  EXPECT_NEAR(b.beta_max(), cn / kn, 1e-15 * cn / kn);
  EXPECT_NEAR(b.zeta_max(), 0.5 * (cn / kn) * b.omega_max(), 1e-14);
  EXPECT_NEAR(b.zeta_max(), xi, 1e-12);
  const double omega = std::sqrt(2.0 * kn / m);
  const double exact = 2.0 / omega * (std::sqrt(1 + xi * xi) - xi);
  EXPECT_LE(b.critical(), exact * (1 + 1e-12));
  EXPECT_NEAR(b.critical(), exact, 1e-12 * exact);
  // Heavily damped contacts cut the step well below the undamped one (factor ~0.35 at 1.3).
  EXPECT_LT(b.critical(), 0.4 * b.critical_undamped());
}

// Pair with normal and tangential springs and their own damping ratios: the exact pair modes are
// normal (omega^2 = 2 k_n / m, zeta = xi_n) and tangential at the contact points (omega^2 =
// k_t (3.5/m + 3.5/m), zeta = xi_t); the bound's damped step is below both exact limits.
TEST(CriticalStepBound, DampedPairWithTangentialBelowExactLimit) {
  const double m = 4.1e-5, rho = 1e-3, kn = 1e8, xi_n = 1.3, xi_t = 0.4;
  for (double ratio : {0.1, 0.5, 1.0}) {
    const double kt = ratio * kn;
    const double cn = xi_n * law::critical_damping(m, m, kn);
    const double ct = xi_t * law::critical_damping(m, m, kt);
    CriticalStepBound b;
    b.add_pair(kn, kt, cn, ct, m, 1, m, 1);
    // Exact tangential mode frequency from the 4x4 (u_a, th_a, u_b, th_b) problem of the pair.
    const double J = 0.4 * m * rho * rho;
    Eigen::Vector4d c(-1.0, -rho, 1.0, -rho);  // relative tangential slip of the contact points
    Eigen::Vector4d minv(1 / m, 1 / J, 1 / m, 1 / J);
    const double lam_t = kt * c.cwiseProduct(minv).dot(c);
    EXPECT_NEAR(lam_t, 7.0 * kt / m, 1e-12 * lam_t);
    const double om_n = std::sqrt(2.0 * kn / m), om_t = std::sqrt(lam_t);
    const double zeta_t = 0.5 * (ct / kt) * om_t;
    const double exact = std::min(critical_step(om_n, xi_n), critical_step(om_t, zeta_t));
    EXPECT_LE(b.critical(), exact * (1 + 1e-12)) << ratio;
    EXPECT_GE(b.omega_max(), std::max(om_n, om_t) * (1 - 1e-12)) << ratio;
  }
}

// merge combines bounds from several ranks by taking the maxima.
TEST(CriticalStepBound, MergeTakesMaxima) {
  CriticalStepBound a;
  a.add_pair(1e8, 0, 1e3, 0, 1e-5, 1, 1e-5, 1);
  const double lam = a.lambda_max(), beta = a.beta_max();
  a.merge(0.5 * lam, 2.0 * beta);
  EXPECT_EQ(a.lambda_max(), lam);
  EXPECT_EQ(a.beta_max(), 2.0 * beta);
  a.merge(3.0 * lam, 0.0);
  EXPECT_EQ(a.lambda_max(), 3.0 * lam);
}

}  // namespace
}  // namespace ddem
