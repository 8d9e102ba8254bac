// The converged scheme's Newton Jacobian and initial guess (paper Eq. 32, docs/schemes.md).
//
// With positions, topology and bond states frozen during the solve, the strains enter the
// forces only through the normal overlap, delta_c = ... + rho_i n.eps_i.n + rho_j n.eps_j.n
// (Eq. 29-31), and the normal force k_n delta_c - c_n v_rn is affine in it; tangential springs
// and dashpots do not depend on the strains (bonded pairs; a sliding unbonded pair's Coulomb cap
// does, and is left out: Newton then converges linearly instead of in one step). With
// G_i = D : sigma_i and sigma_i = (1/V_i) sum sym(arm (x) f) (Eq. 22), a contact k of particle
// i with j contributes to d(eps - G)_i / d eps_j the rank-one block
//   (rho_i / V_i) k_n rho_j  D:(n n)  (x)  m(n),   m = (nx^2, ny^2, nz^2, 2nxny, 2nynz, 2nxnz),
// and to the diagonal block the same with rho_i for rho_j; a wall contact adds to the diagonal.
#include <algorithm>

#include "ddem/parallel/collective.hpp"
#include "ddem/solver/simulation.hpp"

namespace ddem {

namespace {

// block += coef * D:(n n) (x) m(n), 6 x 6 column-major, strain order xx yy zz xy yz xz.
void add_normal_block(double* block, double coef, const Vec3& n,
                      const law::ParticleElasticity& el) {
  const Sym3 u = law::strain_from_stress(
      {n.x * n.x, n.y * n.y, n.z * n.z, n.x * n.y, n.y * n.z, n.x * n.z}, el);
  const double ua[6] = {u.xx, u.yy, u.zz, u.xy, u.yz, u.xz};
  const double m[6] = {n.x * n.x,       n.y * n.y,       n.z * n.z,
                       2.0 * n.x * n.y, 2.0 * n.y * n.z, 2.0 * n.x * n.z};
  for (int r = 0; r < 6; ++r)
    for (int c = 0; c < 6; ++c) block[6 * c + r] += coef * ua[r] * m[c];
}

// q = n n in the strain order xx yy zz xy yz xz (tensor components).
void set_outer(double* q, const Vec3& n) {
  q[0] = n.x * n.x, q[1] = n.y * n.y, q[2] = n.z * n.z;
  q[3] = n.x * n.y, q[4] = n.y * n.z, q[5] = n.x * n.z;
}

}  // namespace

void Simulation::jacobian_pattern(BlockJacobian& J) {
  // Global block numbering: the owned particles of rank 0 first, then rank 1, ... in local
  // order; ghosts learn their owner's number from the halo.
  const std::vector<std::int64_t> counts =
      all_gather_equal(comm_, std::vector<std::int64_t>{static_cast<std::int64_t>(p_.n_owned)});
  J.first_row = 0;
  J.global_rows = 0;
  for (int r = 0; r < static_cast<int>(counts.size()); ++r) {
    if (r < rank_) J.first_row += counts[static_cast<std::size_t>(r)];
    J.global_rows += counts[static_cast<std::size_t>(r)];
  }
  std::vector<double> index(p_.size(), -1.0);
  for (std::size_t i = 0; i < p_.n_owned; ++i)
    index[i] = static_cast<double>(J.first_row + static_cast<std::int64_t>(i));
  halo_.refresh_values(p_, index);
  // One block per contact of the particle (open or not: the pattern lasts until the next
  // rebuild) and the diagonal block first.
  J.row_offset.assign(p_.n_owned + 1, 0);
  J.col.clear();
  for (std::size_t i = 0; i < p_.n_owned; ++i) {
    J.col.push_back(static_cast<std::int64_t>(index[i]));
    if (J.diagonal_only) {
      J.row_offset[i + 1] = static_cast<std::int64_t>(J.col.size());
      continue;
    }
    for (auto e = contacts_.adj_offset[i]; e < contacts_.adj_offset[i + 1]; ++e) {
      const std::uint32_t k = contacts_.adj_contact[e];
      const std::uint32_t j = contacts_.adj_is_a[e] ? contacts_.b[k] : contacts_.a[k];
      J.col.push_back(static_cast<std::int64_t>(index[j]));
    }
    J.row_offset[i + 1] = static_cast<std::int64_t>(J.col.size());
  }
  J.values.assign(36 * J.col.size(), 0.0);
  J.pattern = ++jacobian_patterns_;
  jacobian_rebuild_ = rebuilds_;
}

void Simulation::strain_jacobian(BlockJacobian& J, bool values) {
  if (jacobian_rebuild_ != rebuilds_ || J.row_offset.size() != p_.n_owned + 1) jacobian_pattern(J);
  if (!values) return;
  std::fill(J.values.begin(), J.values.end(), 0.0);
  const double kn = sc_.material.kn;
  const std::vector<std::uint8_t>& frozen = pass_.frozen();
  for (std::size_t i = 0; i < p_.n_owned; ++i) {
    const auto first = static_cast<std::size_t>(J.row_offset[i]);
    double* diag = J.values.data() + 36 * first;
    for (int d = 0; d < 6; ++d) diag[7 * d] = 1.0;  // d eps / d eps
    const double rho_i = p_.radius[i];
    const double scale = rho_i / sphere_volume(rho_i) * kn;
    std::size_t slot = first + 1;
    double rank_one[36];
    for (auto e = contacts_.adj_offset[i]; e < contacts_.adj_offset[i + 1]; ++e, ++slot) {
      const std::uint32_t k = contacts_.adj_contact[e];
      // The pairs that carry a normal spring in the trial evaluations (contact_pass.cpp).
      if (contacts_.state[k] != BondState::intact && !frozen[k]) continue;
      const std::uint32_t j = contacts_.adj_is_a[e] ? contacts_.b[k] : contacts_.a[k];
      const Vec3 d = p_.x[j] - p_.x[i];
      const Vec3 n = (1.0 / norm(d)) * d;
      std::fill(rank_one, rank_one + 36, 0.0);
      add_normal_block(rank_one, 1.0, n, elasticity_);
      const double ci = scale * rho_i, cj = scale * p_.radius[j];
      for (int q = 0; q < 36; ++q) diag[q] += ci * rank_one[q];
      if (J.diagonal_only) continue;
      double* off = J.values.data() + 36 * slot;
      for (int q = 0; q < 36; ++q) off[q] += cj * rank_one[q];
    }
    for (const WallState& w : walls_)
      if (w.spec.deformed_overlap && w.frozen[i])
        add_normal_block(diag, rho_i / sphere_volume(rho_i) * w.spec.kn * rho_i, w.spec.normal,
                         elasticity_);
  }
}

void Simulation::prepare_jacobian_operator() {
  // Per solve (positions and topology are frozen): the springs of the contact operator, each
  // with q = n n (xx yy zz xy yz xz) and the two rows' coefficients (rho / V) k_n; wall springs
  // go into their particle's diagonal term. jacobian_apply is then a loop over this list.
  const double kn = sc_.material.kn;
  const std::vector<std::uint8_t>& frozen = pass_.frozen();
  JacobianOperator& op = jacobian_op_;
  op.springs.clear();
  for (std::uint32_t k = 0; k < contacts_.size(); ++k) {
    if (contacts_.state[k] != BondState::intact && !frozen[k]) continue;
    const std::uint32_t i = contacts_.a[k], j = contacts_.b[k];
    const bool own_i = i < p_.n_owned, own_j = j < p_.n_owned;
    if (!own_i && !own_j) continue;
    const Vec3 d = p_.x[j] - p_.x[i];
    const double ri = p_.radius[i], rj = p_.radius[j];
    JacobianOperator::Spring sp{i,
                                j,
                                ri,
                                rj,
                                own_i ? ri / sphere_volume(ri) * kn : 0.0,
                                own_j ? rj / sphere_volume(rj) * kn : 0.0,
                                {}};
    set_outer(sp.q, (1.0 / norm(d)) * d);
    op.springs.push_back(sp);
  }
  op.wall_springs.clear();
  for (const WallState& w : walls_) {
    if (!w.spec.deformed_overlap) continue;
    JacobianOperator::Spring sp{0, 0, 0.0, 0.0, 0.0, 0.0, {}};
    set_outer(sp.q, w.spec.normal);  // one normal per wall
    for (std::uint32_t i = 0; i < p_.n_owned; ++i)
      if (w.frozen[i]) {
        sp.i = sp.j = i;
        sp.rho_i = p_.radius[i];
        sp.coef_i = sp.rho_i / sphere_volume(sp.rho_i) * w.spec.kn;
        op.wall_springs.push_back(sp);
      }
  }
}

void Simulation::jacobian_apply(const double* v, double* out) {
  // out = J v = v + sum over springs of (rho_a / V_a) k D:(n n) s for each owned end a, with
  // s = (n n):(rho_i v_i + rho_j v_j): the rank-one blocks of strain_jacobian, never stored.
  // D:(n n) = ((1 + nu) n n - nu I) / E_p for the isotropic particles (Eq. 25), tr(n n) = 1.
  jacobian_v_.resize(6 * p_.size());
  std::copy(v, v + 6 * p_.n_owned, jacobian_v_.begin());
  halo_.refresh_blocks(p_, jacobian_v_, 6);
  const double* w = jacobian_v_.data();
  std::copy(v, v + 6 * p_.n_owned, out);
  const double a = (1.0 + elasticity_.nu) / elasticity_.E, b = elasticity_.nu / elasticity_.E;
  auto add = [&](const JacobianOperator::Spring& sp, bool pair) {
    const double* q = sp.q;
    const double* vi = w + 6 * sp.i;
    auto qv = [q](const double* x) {
      return q[0] * x[0] + q[1] * x[1] + q[2] * x[2] +
             2.0 * (q[3] * x[3] + q[4] * x[4] + q[5] * x[5]);
    };
    const double s = sp.rho_i * qv(vi) + (pair ? sp.rho_j * qv(w + 6 * sp.j) : 0.0);
    auto row = [&](double coef, std::uint32_t r) {
      double* o = out + 6 * r;
      const double ca = coef * s * a, cb = coef * s * b;
      o[0] += ca * q[0] - cb, o[1] += ca * q[1] - cb, o[2] += ca * q[2] - cb;
      o[3] += ca * q[3], o[4] += ca * q[4], o[5] += ca * q[5];
    };
    if (sp.coef_i != 0.0) row(sp.coef_i, sp.i);
    if (sp.coef_j != 0.0) row(sp.coef_j, sp.j);
  };
  for (const auto& sp : jacobian_op_.springs) add(sp, true);
  for (const auto& sp : jacobian_op_.wall_springs) add(sp, false);
}

void Simulation::guess_strains(std::vector<double>& eps) const {
  // Polynomial extrapolation in the step index from the last converged strains (the time step
  // is constant): order 1 uses two, order 2 three; fewer are used while the history is short.
  const std::size_t order =
      std::min<std::size_t>(static_cast<std::size_t>(std::max(solver_->extrapolation_order(), 0)),
                            strain_history_.empty() ? 0 : strain_history_.size() - 1);
  // Order 0, no history, or of particles since migrated: the strains at hand (the previous
  // step's, as the commit pass left them).
  if (order == 0 || strain_history_.empty() || history_gid_.size() != p_.n_owned ||
      !std::equal(history_gid_.begin(), history_gid_.end(), p_.gid.begin()))
    return;
  const std::vector<double>& e0 = strain_history_[0];
  for (std::size_t k = 0; k < eps.size(); ++k) {
    if (order == 1)
      eps[k] = 2.0 * e0[k] - strain_history_[1][k];
    else
      eps[k] = 3.0 * e0[k] - 3.0 * strain_history_[1][k] + strain_history_[2][k];
  }
}

void Simulation::remember_strains(const std::vector<double>& eps) {
  // A migration reorders the owned particles: the history restarts.
  const bool same = history_gid_.size() == p_.n_owned &&
                    std::equal(history_gid_.begin(), history_gid_.end(), p_.gid.begin());
  if (!same) {
    strain_history_.clear();
    history_gid_.assign(p_.gid.begin(), p_.gid.begin() + static_cast<std::ptrdiff_t>(p_.n_owned));
  }
  const std::size_t keep =
      static_cast<std::size_t>(std::max(solver_->extrapolation_order(), 0)) + 1;
  strain_history_.insert(strain_history_.begin(), eps);
  if (strain_history_.size() > keep) strain_history_.resize(keep);
}

}  // namespace ddem
