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

// y = W_i x = V_i T D^-1 x for one particle (6 values, strain order; T doubles the shear
// components): strain_weight's W, and the first term of the weighted contact operator.
inline void weigh(const double* x, double volume, const law::ParticleElasticity& el, double* y) {
  const Sym3 t = volume * law::stress_from_strain({x[0], x[1], x[2], x[3], x[4], x[5]}, el);
  y[0] = t.xx, y[1] = t.yy, y[2] = t.zz, y[3] = 2.0 * t.xy, y[4] = 2.0 * t.yz, y[5] = 2.0 * t.xz;
}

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

// n n of a spring in the strain order xx yy zz xy yz xz (set_outer's), and its projection
// (n n):x of a tensor stored as six values, the shear terms doubled (tensor components).
struct SpringOuter {
  double q0, q1, q2, q3, q4, q5;
  explicit SpringOuter(const Vec3& e)
      : q0(e.x * e.x), q1(e.y * e.y), q2(e.z * e.z), q3(e.x * e.y), q4(e.y * e.z), q5(e.x * e.z) {}
  double operator()(const Sym3& x) const {
    return q0 * x.xx + q1 * x.yy + q2 * x.zz + 2.0 * (q3 * x.xy + q4 * x.yz + q5 * x.xz);
  }
};

// The contact operator's first loop: per spring s = (n n):(rho_i v_i + rho_j v_j) (v as six
// doubles per particle, read as a Sym3 of the same order); with v2, the same for it in s's odd
// entries (the springs read once for both). Restrict parameters and two targets, as the contact
// pass's bond kernel (AVX2 and the build's, no FMA): the loop vectorises.
template <bool Pair>
[[gnu::noinline, gnu::target_clones("avx2", "default")]] void spring_projections(
    const std::uint32_t* __restrict i, const std::uint32_t* __restrict j,
    const double* __restrict rho_i, const double* __restrict rho_j, const Vec3* __restrict n,
    std::size_t count, const Sym3* __restrict v, const Sym3* __restrict v2, double* __restrict s) {
  for (std::size_t k = 0; k < count; ++k) {
    const SpringOuter q(n[k]);
    if constexpr (Pair) {
      s[2 * k] = rho_i[k] * q(v[i[k]]) + rho_j[k] * q(v[j[k]]);
      s[2 * k + 1] = rho_i[k] * q(v2[i[k]]) + rho_j[k] * q(v2[j[k]]);
    } else {
      s[k] = rho_i[k] * q(v[i[k]]) + rho_j[k] * q(v[j[k]]);
    }
  }
}

}  // namespace

const ContactAdjacency& Simulation::adjacency() {
  if (adjacency_rebuild_ != rebuilds_ || adjacency_.offset.size() != p_.n_owned + 1) {
    adjacency_ = ContactAdjacency(p_, contacts_);
    adjacency_rebuild_ = rebuilds_;
  }
  return adjacency_;
}

void Simulation::jacobian_pattern(BlockJacobian& J) {
  const ContactAdjacency& adj = adjacency();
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
  const std::vector<std::int64_t> old_col = std::move(J.col);
  J.row_offset.assign(p_.n_owned + 1, 0);
  J.col.clear();
  for (std::size_t i = 0; i < p_.n_owned; ++i) {
    J.col.push_back(static_cast<std::int64_t>(index[i]));
    if (J.diagonal_only) {
      J.row_offset[i + 1] = static_cast<std::int64_t>(J.col.size());
      continue;
    }
    for (auto e = adj.offset[i]; e < adj.offset[i + 1]; ++e)
      J.col.push_back(static_cast<std::int64_t>(index[adj.partner(contacts_, e)]));
    J.row_offset[i + 1] = static_cast<std::int64_t>(J.col.size());
  }
  J.values.assign(36 * J.col.size(), 0.0);
  // The block diagonal alone (the contact operator's) keeps its pattern, and the solver its
  // objects and guess history, while the owned particles and their numbering stay the same
  // (a rebuild without migration); any other pattern is new at every rebuild. The numbering
  // alone can stay after a migration that keeps every rank's count: the owned particles are
  // then compared with those of the last solve (the strain history's), so that the solver's
  // stored solutions (the Fischer guess) are not those of other particles.
  const bool local_same =
      J.diagonal_only && J.pattern != 0 && J.col == old_col && history_is_of_owned();
  const bool same = global_min(comm_, local_same ? 1.0 : 0.0) == 1.0;  // on every rank
  if (!same) J.pattern = ++jacobian_patterns_;
  J.contact_set = static_cast<std::uint64_t>(rebuilds_) + 1;
  jacobian_rebuild_ = rebuilds_;
}

void Simulation::strain_jacobian(BlockJacobian& J, bool values) {
  if (jacobian_rebuild_ != rebuilds_ || J.row_offset.size() != p_.n_owned + 1) jacobian_pattern(J);
  if (!values) return;
  const ContactAdjacency& adj = adjacency();
  std::fill(J.values.begin(), J.values.end(), 0.0);
  const double kn = sc_.material.kn;
  // A local copy: the block stores (doubles) could alias the member, reloaded per contact.
  const law::ParticleElasticity elasticity = elasticity_;
  const std::vector<std::uint8_t>& frozen = pass_.frozen();
  for (std::size_t i = 0; i < p_.n_owned; ++i) {
    const auto first = static_cast<std::size_t>(J.row_offset[i]);
    double* diag = J.values.data() + 36 * first;
    for (int d = 0; d < 6; ++d) diag[7 * d] = 1.0;  // d eps / d eps
    const double rho_i = p_.radius[i];
    const double scale = rho_i / sphere_volume(rho_i) * kn;
    std::size_t slot = first + 1;
    double rank_one[36];
    for (auto e = adj.offset[i]; e < adj.offset[i + 1]; ++e, ++slot) {
      const std::uint32_t k = adj.contact[e];
      // The pairs that carry a normal spring in the trial evaluations (contact_pass.cpp).
      if (contacts_.state[k] != BondState::intact && !frozen[k]) continue;
      const std::uint32_t j = adj.partner(contacts_, e);
      const Vec3 d = p_.x[j] - p_.x[i];
      const Vec3 n = (1.0 / norm(d)) * d;
      std::fill(rank_one, rank_one + 36, 0.0);
      add_normal_block(rank_one, 1.0, n, elasticity);
      const double ci = scale * rho_i, cj = scale * p_.radius[j];
      for (int q = 0; q < 36; ++q) diag[q] += ci * rank_one[q];
      if (J.diagonal_only) continue;
      double* off = J.values.data() + 36 * slot;
      for (int q = 0; q < 36; ++q) off[q] += cj * rank_one[q];
    }
    for (const WallState& w : walls_)
      if (w.spec.deformed_overlap && w.frozen[i])
        add_normal_block(diag, rho_i / sphere_volume(rho_i) * w.spec.kn * rho_i, w.spec.normal,
                         elasticity);
  }
}

void Simulation::prepare_jacobian_operator() {
  // Per solve (positions and topology are frozen): the springs of the contact operator, each
  // with q = n n (xx yy zz xy yz xz), every owned particle's springs, and the wall springs.
  // jacobian_apply is then two loops over these lists.
  const double kn = sc_.material.kn;
  const ContactAdjacency& adj = adjacency();
  const std::vector<std::uint8_t>& frozen = pass_.frozen();
  const std::vector<Vec3>& normal = pass_.normals();  // of these positions (freeze_topology)
  JacobianOperator& op = jacobian_op_;
  // The same springs as in the last solve unless the contact list was rebuilt or a pair started
  // or stopped carrying one: then only their normals are new.
  bool same = op.rebuild == rebuilds_ && op.carries.size() == contacts_.size() &&
              op.offset.size() == p_.n_owned + 1;
  if (!same) op.carries.assign(contacts_.size(), 0);
  for (std::uint32_t k = 0; k < contacts_.size(); ++k) {
    const bool carries = (contacts_.state[k] == BondState::intact || frozen[k]) &&
                         (contacts_.a[k] < p_.n_owned || contacts_.b[k] < p_.n_owned);
    same = same && op.carries[k] == carries;
    op.carries[k] = carries ? 1 : 0;
  }
  if (same) {
    for (std::uint32_t k = 0; k < contacts_.size(); ++k)
      if (const std::int32_t sk = op.spring_of_contact[k]; sk >= 0)
        op.springs.n[static_cast<std::size_t>(sk)] = normal[k];
    prepare_wall_springs();
    return;
  }
  op.rebuild = rebuilds_;
  op.springs.clear();
  op.spring_of_contact.assign(contacts_.size(), -1);
  for (std::uint32_t k = 0; k < contacts_.size(); ++k) {
    if (!op.carries[k]) continue;
    const std::uint32_t i = contacts_.a[k], j = contacts_.b[k];
    op.spring_of_contact[k] = static_cast<std::int32_t>(op.springs.size());
    op.springs.push_back(i, j, p_.radius[i], p_.radius[j], normal[k]);
  }
  op.offset.assign(p_.n_owned + 1, 0);
  op.of.clear();
  op.coef.resize(p_.n_owned);
  op.volume.resize(p_.n_owned);
  op.inverse_volume.resize(p_.n_owned);
  for (std::size_t i = 0; i < p_.n_owned; ++i) {
    for (auto e = adj.offset[i]; e < adj.offset[i + 1]; ++e)
      if (const std::int32_t sk = op.spring_of_contact[adj.contact[e]]; sk >= 0)
        op.of.push_back(static_cast<std::uint32_t>(sk));
    op.offset[i + 1] = static_cast<std::uint32_t>(op.of.size());
    op.coef[i] = p_.radius[i] / sphere_volume(p_.radius[i]) * kn;
    op.volume[i] = sphere_volume(p_.radius[i]);
    op.inverse_volume[i] = 1.0 / op.volume[i];
  }
  op.s.resize(op.springs.size());
  prepare_wall_springs();
}

void Simulation::prepare_wall_springs() {
  JacobianOperator& op = jacobian_op_;
  op.walls.clear();
  for (const WallState& w : walls_) {
    if (!w.spec.deformed_overlap) continue;
    JacobianOperator::WallSpring sp{0, 0.0, {}};
    set_outer(sp.q, w.spec.normal);  // one normal per wall
    for (std::uint32_t i = 0; i < p_.n_owned; ++i)
      if (w.frozen[i]) {
        const double rho = p_.radius[i];
        sp.i = i;
        sp.coef = rho * rho / sphere_volume(rho) * w.spec.kn;
        op.walls.push_back(sp);
      }
  }
}

void Simulation::jacobian_apply(const double* v, double* out) {
  apply_contact_operator<false, false>(v, out, nullptr, nullptr);
}

double Simulation::weighted_jacobian_apply(const double* v, double* out) {
  return apply_contact_operator<true, false>(v, out, nullptr, nullptr);
}

double Simulation::weighted_jacobian_apply_pair(const double* v, double* out, const double* v2,
                                                double* out2) {
  return apply_contact_operator<true, true>(v, out, v2, out2);
}

namespace {

// o += D:t, D:t = a t - b tr(t) I (a = (1 + nu) / E_p, b = nu / E_p, Eq. 25): J v's term.
inline void add_compliance(double* __restrict o, const double t[6], double a, double b) {
  const double trace = b * (t[0] + t[1] + t[2]);
  for (int m = 0; m < 3; ++m) o[m] += a * t[m] - trace;
  for (int m = 3; m < 6; ++m) o[m] += a * t[m];
}

// o += V T t (T doubles the shear components): W J v's term.
inline void add_weighted(double* __restrict o, const double t[6], double volume) {
  for (int m = 0; m < 3; ++m) o[m] += volume * t[m];
  for (int m = 3; m < 6; ++m) o[m] += 2.0 * volume * t[m];
}

}  // namespace

const double* Simulation::with_ghosts(const double* v, std::vector<double>& buffer) {
  if (p_.size() == p_.n_owned) return v;  // no ghosts
  buffer.resize(6 * p_.size());
  std::copy(v, v + 6 * p_.n_owned, buffer.begin());
  halo_.refresh_blocks(p_, buffer, 6);
  return buffer.data();
}

template <bool Weighted>
void Simulation::add_wall_terms(const double* in, double* out) const {
  // The touching walls with the deformed overlap: a spring of the wall's normal each.
  const JacobianOperator& op = jacobian_op_;
  const double a = (1.0 + elasticity_.nu) / elasticity_.E, b = elasticity_.nu / elasticity_.E;
  auto qv = [](const double* q, const double* x) {
    return q[0] * x[0] + q[1] * x[1] + q[2] * x[2] +
           2.0 * (q[3] * x[3] + q[4] * x[4] + q[5] * x[5]);
  };
  for (const auto& ws : op.walls) {
    double t[6];
    const double c = ws.coef * qv(ws.q, in + 6 * ws.i);
    for (int m = 0; m < 6; ++m) t[m] = c * ws.q[m];
    if constexpr (Weighted)
      add_weighted(out + 6 * ws.i, t, op.volume[ws.i]);
    else
      add_compliance(out + 6 * ws.i, t, a, b);
  }
}

template <bool Weighted, bool Pair>
double Simulation::apply_contact_operator(const double* v, double* out, const double* v2,
                                          double* out2) {
  // out = J v = v + D:T_a, T_a = (rho_a / V_a) k_n sum over the springs of particle a of
  // s (n n), s = (n n):(rho_i v_i + rho_j v_j): the rank-one blocks of strain_jacobian, never
  // stored. D:T = ((1 + nu) T - nu tr(T) I) / E_p for the isotropic particles (Eq. 25). First
  // s per spring, then each owned particle sums its springs (no scattered updates).
  // Weighted: out = W J v = V_a T D^-1 v_a + V_a T T_a (strain_weight), in the same loop, and
  // the local v.out returned (the fused CG's inner product; after the walls' terms if any).
  // Pair: out2 = W J v2 as well, in the same passes over the springs and the particles' lists
  // (the fused CG's initial residual and the stopping test's product); the same operations per
  // vector, so each result has the bits of its own product.
  static_assert(Weighted || !Pair, "the pair product is the weighted one");
  const std::size_t n_owned = p_.n_owned;
  const double* w = with_ghosts(v, jacobian_v_);
  const double* w2 = Pair ? with_ghosts(v2, jacobian_v2_) : nullptr;
  const JacobianOperator& op = jacobian_op_;
  const JacobianOperator::Springs& sp = op.springs;
  std::vector<double>& s_store = Pair ? jacobian_s2_ : jacobian_op_.s;
  s_store.resize((Pair ? 2 : 1) * sp.size());
  spring_projections<Pair>(sp.i.data(), sp.j.data(), sp.rho_i.data(), sp.rho_j.data(), sp.n.data(),
                           sp.size(), reinterpret_cast<const Sym3*>(w),
                           reinterpret_cast<const Sym3*>(w2), s_store.data());
  const double* s = s_store.data();
  const double a = (1.0 + elasticity_.nu) / elasticity_.E, b = elasticity_.nu / elasticity_.E;
  const law::ParticleElasticity elasticity = elasticity_;  // a local: the stores cannot alias it
  double dot = 0.0;
  for (std::size_t r = 0; r < n_owned; ++r) {
    double t[6] = {0, 0, 0, 0, 0, 0}, t2[6] = {0, 0, 0, 0, 0, 0};
    for (std::uint32_t e = op.offset[r]; e < op.offset[r + 1]; ++e) {
      const std::uint32_t k = op.of[e];
      double q[6];
      set_outer(q, op.springs.n[k]);
      const double sk = s[Pair ? 2 * k : k];
      for (int m = 0; m < 6; ++m) t[m] += sk * q[m];
      if constexpr (Pair) {
        const double sk2 = s[2 * k + 1];
        for (int m = 0; m < 6; ++m) t2[m] += sk2 * q[m];
      }
    }
    for (double& x : t) x *= op.coef[r];
    double* o = out + 6 * r;
    const double* x = v + 6 * r;
    if constexpr (Weighted) {  // W J v: W v (weigh), plus V T t
      weigh(x, op.volume[r], elasticity, o);
      add_weighted(o, t, op.volume[r]);
      dot +=
          ((x[0] * o[0] + x[1] * o[1]) + (x[2] * o[2] + x[3] * o[3])) + (x[4] * o[4] + x[5] * o[5]);
    } else {
      for (int m = 0; m < 6; ++m) o[m] = x[m];
      add_compliance(o, t, a, b);
    }
    if constexpr (Pair) {
      for (double& y : t2) y *= op.coef[r];
      weigh(v2 + 6 * r, op.volume[r], elasticity, out2 + 6 * r);
      add_weighted(out2 + 6 * r, t2, op.volume[r]);
    }
  }
  add_wall_terms<Weighted>(w, out);
  if constexpr (Pair) add_wall_terms<true>(w2, out2);
  if (!Weighted) return 0.0;
  if (!op.walls.empty()) {  // the walls' terms came after the sums
    dot = 0.0;
    for (std::size_t k = 0; k < 6 * n_owned; ++k) dot += v[k] * out[k];
  }
  return dot;
}

namespace {

// weighted_cg_update's loop, with the optional updates decided outside it: one pass over the
// particles (the vectors of a large specimen do not fit in the caches, and a second pass would
// read r again), each inner product in six partial sums, one per component, so that no single
// chain of additions holds the loop up. Two targets, no FMA, as the contact pass's kernels.
template <bool UpdateR, bool UpdateX>
[[gnu::noinline, gnu::target_clones("avx2", "default")]] void cg_update_loop(
    std::size_t n, double alpha, const double* __restrict p, const double* __restrict q,
    double* __restrict x, double* __restrict r, double* __restrict z,
    const double* __restrict inverse_volume, double a, double b, double* __restrict sums) {
  double rz[6] = {0, 0, 0, 0, 0, 0}, zz[6] = {0, 0, 0, 0, 0, 0};
  const double half_a = 0.5 * a;
  for (std::size_t i = 0; i < n; ++i) {
    double* ri = r + 6 * i;
    if constexpr (UpdateR)
      for (int m = 0; m < 6; ++m) ri[m] -= alpha * q[6 * i + m];
    if constexpr (UpdateX)
      for (int m = 0; m < 6; ++m) x[6 * i + m] += alpha * p[6 * i + m];
    // W^-1 r: the compliance over the volume, D:s = a s - b tr(s) I, shear halved (T^-1).
    const double c = inverse_volume[i], trace = b * (ri[0] + ri[1] + ri[2]);
    double zl[6];
    for (int m = 0; m < 3; ++m) zl[m] = c * (a * ri[m] - trace);
    for (int m = 3; m < 6; ++m) zl[m] = c * (half_a * ri[m]);
    double* zi = z + 6 * i;
    for (int m = 0; m < 6; ++m) {
      zi[m] = zl[m];
      rz[m] += ri[m] * zl[m];
      zz[m] += zl[m] * zl[m];
    }
  }
  sums[0] += ((rz[0] + rz[1]) + (rz[2] + rz[3])) + (rz[4] + rz[5]);
  sums[1] += ((zz[0] + zz[1]) + (zz[2] + zz[3])) + (zz[4] + zz[5]);
}

}  // namespace

void Simulation::weighted_cg_update(double alpha, const double* p, const double* q, double* x,
                                    double* r, double* z, double* sums) const {
  // strain_weight's W^-1 on the updated r, in the same pass as the updates and both inner
  // products. D of Eq. 25 for the isotropic particles: ((1 + nu) s - nu tr(s) I) / E_p.
  const double a = (1.0 + elasticity_.nu) / elasticity_.E, b = elasticity_.nu / elasticity_.E;
  const double* iv = jacobian_op_.inverse_volume.data();
  const std::size_t n = p_.n_owned;
  if (q && x)
    cg_update_loop<true, true>(n, alpha, p, q, x, r, z, iv, a, b, sums);
  else if (q)
    cg_update_loop<true, false>(n, alpha, p, q, x, r, z, iv, a, b, sums);
  else
    cg_update_loop<false, false>(n, alpha, p, q, x, r, z, iv, a, b, sums);
}

void Simulation::strain_weight(const double* in, double* out, bool inverse) const {
  // W_i = V_i T D^-1, T = diag(1, 1, 1, 2, 2, 2) (the doubled shear of m(n)): on an affine step
  // W J = W + sum_k k_n u_k u_k^T, with u_k = (rho_i m(n) at i, rho_j m(n) at j), is symmetric
  // positive definite (docs/schemes.md), so the affine solve can run CG on it.
  const law::ParticleElasticity el = elasticity_;
  for (std::size_t i = 0; i < p_.n_owned; ++i) {
    const double* x = in + 6 * i;
    double* y = out + 6 * i;
    const double volume = sphere_volume(p_.radius[i]);
    if (!inverse) {
      weigh(x, volume, el, y);
      continue;
    }
    const Sym3 t = (1.0 / volume) * law::strain_from_stress(
                                        {x[0], x[1], x[2], 0.5 * x[3], 0.5 * x[4], 0.5 * x[5]}, el);
    y[0] = t.xx, y[1] = t.yy, y[2] = t.zz, y[3] = t.xy, y[4] = t.yz, y[5] = t.xz;
  }
}

void Simulation::guess_strains(std::vector<double>& eps) const {
  // Polynomial extrapolation in the step index from the last converged strains (the time step
  // is constant): order 1 uses two, order 2 three; fewer are used while the history is short.
  const std::size_t order =
      std::min<std::size_t>(static_cast<std::size_t>(std::max(solver_->extrapolation_order(), 0)),
                            strain_history_.empty() ? 0 : strain_history_.size() - 1);
  // Order 0, no history, or of particles since migrated: the strains at hand (the previous
  // step's, as the commit pass left them).
  if (order == 0 || strain_history_.empty() || !history_is_of_owned()) return;
  const std::vector<double>& e0 = strain_history_[0];
  for (std::size_t k = 0; k < eps.size(); ++k) {
    if (order == 1)
      eps[k] = 2.0 * e0[k] - strain_history_[1][k];
    else if (order == 2)
      eps[k] = 3.0 * e0[k] - 3.0 * strain_history_[1][k] + strain_history_[2][k];
    else
      eps[k] = 4.0 * e0[k] - 6.0 * strain_history_[1][k] + 4.0 * strain_history_[2][k] -
               strain_history_[3][k];
  }
}

bool Simulation::history_is_of_owned() const {
  return history_gid_.size() == p_.n_owned &&
         std::equal(history_gid_.begin(), history_gid_.end(), p_.gid.begin());
}

void Simulation::remember_strains(std::vector<double>& eps) {
  // A migration reorders the owned particles: the history restarts.
  if (!history_is_of_owned()) {
    strain_history_.clear();
    history_gid_.assign(p_.gid.begin(), p_.gid.begin() + static_cast<std::ptrdiff_t>(p_.n_owned));
  }
  const std::size_t keep =
      static_cast<std::size_t>(std::max(solver_->extrapolation_order(), 0)) + 1;
  if (strain_history_.size() < keep) strain_history_.emplace_back();
  // The oldest buffer becomes the newest and trades places with eps: no copy, and no
  // allocation once the history is full (eps is refilled at the next solve).
  std::rotate(strain_history_.rbegin(), strain_history_.rbegin() + 1, strain_history_.rend());
  strain_history_.front().swap(eps);
}

}  // namespace ddem
