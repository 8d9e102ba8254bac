// The nonlocal deformation (paper Section 3): the lagged strain update (Eq. 37, optionally
// relaxed), the converged scheme's fixed point (Eq. 32) and the lagged iteration's spectrum.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>

#include "ddem/parallel/collective.hpp"
#include "ddem/solver/simulation.hpp"

namespace ddem {

namespace {

void strains_to_vector(const ParticleStore& p, std::vector<double>& eps) {
  eps.resize(6 * p.n_owned);
  for (std::size_t i = 0; i < p.n_owned; ++i) {
    const Sym3& e = p.strain[i];
    double* out = eps.data() + 6 * i;
    out[0] = e.xx, out[1] = e.yy, out[2] = e.zz, out[3] = e.xy, out[4] = e.yz, out[5] = e.xz;
  }
}

}  // namespace

void Simulation::update_strains() {
  if (!sc_.material.deformable) return;
  const double w = solver_ ? 1.0 : sc_.lagged_relaxation;
  // Locals and raw pointers: through the members, every store to a strain could change the
  // elasticity as far as the compiler knows, and 1 / E would be divided again per particle.
  const law::ParticleElasticity elasticity = elasticity_;
  const Sym3* __restrict stress = p_.stress.data();
  const double* __restrict radius = p_.radius.data();
  Sym3* __restrict strain = p_.strain.data();
  double energy = 0;
  for (std::size_t i = 0; i < p_.n_owned; ++i) {
    const Sym3 fresh = law::strain_from_stress(stress[i], elasticity);
    // Relaxed lagging: eps = (1 - w) eps_old + w eps_new (w = 1: Eq. 37 as in the paper).
    const Sym3 eps = w == 1.0 ? fresh : (1.0 - w) * strain[i] + w * fresh;
    strain[i] = eps;
    energy += law::particle_strain_energy(sphere_volume(radius[i]), stress[i], eps);
  }
  // A diverging lagged scheme shows first as growing particle strain energy (the strains
  // oscillate with growing amplitude while the particles barely move): it joins the kinetic
  // energy in the instability check.
  monitor_.strain_energy_local = energy;
}

void Simulation::set_strains(const double* eps) {
  for (std::size_t i = 0; i < p_.n_owned; ++i) {
    const double* e = eps + 6 * i;
    p_.strain[i] = {e[0], e[1], e[2], e[3], e[4], e[5]};
  }
  halo_.refresh_strain(p_);
}

void Simulation::strain_residual(const double* eps, double* r) {
  // F(x0) after the provisional commit (solve_strains): its stress is that of the guess.
  const bool at_guess = residual_at_guess_;
  residual_at_guess_ = false;
  if (!at_guess) {
    set_strains(eps);
    BondBreakLog no_breaks;                                         // trials never break bonds
    pass_.compute<true, false>(p_, contacts_, clock(), no_breaks);  // the stress only
  }
  wall_forces<false>(walls_, p_, dt_, sc_.material.deformable);
  const law::ParticleElasticity elasticity = elasticity_;  // as in update_strains
  for (std::size_t i = 0; i < p_.n_owned; ++i) {
    const Sym3 g = law::strain_from_stress(p_.stress[i], elasticity);
    const double* e = eps + 6 * i;
    double* out = r + 6 * i;
    out[0] = e[0] - g.xx;
    out[1] = e[1] - g.yy;
    out[2] = e[2] - g.zz;
    out[3] = e[3] - g.xy;
    out[4] = e[4] - g.yz;
    out[5] = e[5] - g.xz;
  }
}

void Simulation::freeze_topology() {
  // Contacts touching at the current strains (the solve's initial guess) may carry force during
  // the trial evaluations; the others stay open. Without this, a pair at zero overlap (a plate
  // touching a layer, say) switches on and off between evaluations and the map is not smooth.
  pass_.freeze(p_, contacts_, sc_.material.deformable);
  freeze_wall_contacts(walls_, p_, sc_.material.deformable);
}

void Simulation::solve_strains() {
  // Eq. 32 at the positions of this step: eps = D : sigma(F(R, eps)), starting from the strains
  // of the previous step (or extrapolated from the last steps' solutions). Topology and bond
  // states stay frozen until the commit pass.
  std::vector<double>& eps = solve_eps_;  // kept between steps: no allocation per step
  strains_to_vector(p_, eps);
  std::vector<double>& previous = solve_previous_;
  previous = eps;
  guess_strains(eps);
  // Where the frozen map is affine (every pair that carries force an intact bond), the commit at
  // the solution is the pass at the guess plus a correction of the bonds' normal forces
  // (ContactPass::provisional): that pass also freezes the topology and gives F(x0), so such a
  // step makes one full contact pass instead of three. Tried when the last step was affine.
  commit_from_guess_ = false;
  const bool provisional = affine_expected_ && solver_->affine_shortcut();
  if (provisional) {
    set_strains(eps.data());
    pass_.provisional(p_, contacts_, clock());
    freeze_wall_contacts(walls_, p_, sc_.material.deformable);
  } else {
    freeze_topology();
  }
  const bool affine = frozen_map_is_affine();
  affine_expected_ = affine;
  residual_at_guess_ = provisional && affine;
  StrainSolver::Jacobian jacobian;
  if (sc_.converged_jacobian == ConvergedJacobian::contact_operator) prepare_jacobian_operator();
  if (solver_->assembled())
    jacobian = [this](BlockJacobian& J, bool values) { strain_jacobian(J, values); };
  if (!fused_cg_.multiply)
    fused_cg_ = {
        [this](const double* v, double* out) { return weighted_jacobian_apply(v, out); },
        [this](double alpha, const double* p, const double* q, double* x, double* r, double* z,
               double* sums) { weighted_cg_update(alpha, p, q, x, r, z, sums); },
        [this](const double* v, double* out, const double* v2, double* out2) {
          return weighted_jacobian_apply_pair(v, out, v2, out2);
        }};
  const StrainSolver::Result res = solver_->solve(
      eps.size(), eps.data(), [this](const double* x, double* r) { strain_residual(x, r); },
      jacobian, previous.data(), [this](const double* v, double* out) { jacobian_apply(v, out); },
      affine,
      [this](const double* in, double* out, bool inverse) { strain_weight(in, out, inverse); },
      [this](const double* v, double* out) { weighted_jacobian_apply(v, out); }, &fused_cg_);
  // The commit can finish the provisional pass if no trial evaluation has run since (one
  // residual evaluation: the one at the guess).
  const bool from_guess =
      !residual_at_guess_ && provisional && affine && res.converged && res.function_evals == 1;
  residual_at_guess_ = false;
  last_solve_ = res;
  solver_iterations_total_ += res.iterations;
  solver_evals_total_ += res.function_evals;
  solver_linear_total_ += res.linear_iterations;
  solver_seconds_.residual += res.residual_seconds;
  solver_seconds_.assembly += res.assembly_seconds;
  solver_seconds_.pc_setup += res.pc_setup_seconds;
  solver_seconds_.total += res.total_seconds;
  if (!res.converged) {
    std::ostringstream msg;
    msg << "the converged scheme's nonlinear solve failed at step " << step_ + 1
        << " (t = " << time_ << " s): SNES reason " << res.reason << " after " << res.iterations
        << " iterations, residual norm " << res.residual_norm
        << ". Try more iterations (-ddem_snes_max_it 200), another method (-ddem_snes_type "
           "ngmres or anderson), a line search (-ddem_snes_linesearch_type bt), or a smaller "
           "time step; -ddem_snes_monitor -ddem_snes_converged_reason show the iterations";
    instability_ = msg.str();
    return;
  }
  if (from_guess) {  // keep the guess, owned and ghosts (set_strains rewrites every entry)
    strain_x0_.swap(p_.strain);
    p_.strain.resize(strain_x0_.size());
  }
  set_strains(eps.data());  // the converged strains, for the commit pass
  remember_strains(eps);    // takes eps's buffer
  commit_from_guess_ = from_guess;
}

bool Simulation::frozen_map_is_affine() const {
  // Bonded springs are affine in the strains (normal force k_n delta_c - c_n v_rn, delta_c
  // affine, Eq. 29-31; tangential parts independent of them). A touching unbonded pair or a
  // touching wall with the deformed overlap is frictional: its normal force is clamped at zero
  // and its Coulomb cap mu f_n follows the strains, so the map is only piecewise affine.
  int nonaffine = 0;
  const std::vector<std::uint8_t>& frozen = pass_.frozen();
  for (std::size_t k = 0; k < contacts_.size() && !nonaffine; ++k)
    nonaffine = frozen[k] && contacts_.state[k] != BondState::intact;
  for (const WallState& w : walls_)
    if (w.spec.deformed_overlap && sc_.material.deformable)
      for (std::size_t i = 0; i < p_.n_owned && !nonaffine; ++i) nonaffine = w.frozen[i];
  return global_max(comm_, static_cast<double>(nonaffine)) == 0.0;
}

Simulation::LaggedSpectrum Simulation::lagged_spectrum(int max_iterations, double tolerance,
                                                       double wall_reach) {
  if (!sc_.material.deformable) return {};
  refresh_ghost_strains();  // between steps they may be those of the update before the last
  const std::size_t n = 6 * p_.n_owned;
  // Saved state: the evaluations below overwrite strains, stresses and forces.
  const ParticleStore saved = p_;
  const ContactStore contacts = contacts_;

  freeze_topology();  // linearise about the current contact state
  // Particles within wall_reach radii of a wall count as touching it, as loading will make them.
  if (wall_reach > 0)
    for (auto& w : walls_)
      for (std::size_t i = 0; i < p_.n_owned; ++i)
        if (dot(p_.x[i] - w.point, w.spec.normal) <= (1.0 + wall_reach) * p_.radius[i])
          w.frozen[i] = 1;
  std::vector<double> eps0, g0(n), trial(n), r(n);
  strains_to_vector(p_, eps0);
  auto G = [&](const std::vector<double>& eps, std::vector<double>& g) {
    strain_residual(eps.data(), r.data());
    for (std::size_t k = 0; k < n; ++k) g[k] = eps[k] - r[k];
  };
  G(eps0, g0);
  // J v by a difference: exact up to round-off where the map is affine (bonded contacts).
  const double step = 1e-6;
  const LinearMap apply = [&](const std::vector<double>& v, std::vector<double>& out) {
    for (std::size_t k = 0; k < n; ++k) trial[k] = eps0[k] + step * v[k];
    G(trial, out);
    for (std::size_t k = 0; k < n; ++k) out[k] = (out[k] - g0[k]) / step;
  };
  // Start vector from the global ids, so that it is the same on any number of ranks.
  std::vector<double> start(n);
  for (std::size_t i = 0; i < p_.n_owned; ++i)
    for (int c = 0; c < 6; ++c) {
      std::uint64_t z = static_cast<std::uint64_t>(p_.gid[i]) * 6 + c + 0x9E3779B97F4A7C15ULL;
      z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
      z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
      start[6 * i + c] = static_cast<double>((z ^ (z >> 31)) >> 11) * 0x1.0p-53 - 0.5;
    }
  const LaggedSpectrum out = extreme_eigenvalues(comm_, apply, start, max_iterations, tolerance);

  p_.strain = saved.strain;
  p_.stress = saved.stress;
  p_.force = saved.force;
  p_.torque = saved.torque;
  p_.n_contacts = saved.n_contacts;
  contacts_ = contacts;
  halo_.refresh_strain(p_);
  return out;
}

Simulation::StabilityEstimate Simulation::stability_estimate(int max_iterations) {
  StabilityEstimate e;
  e.at_rest = lagged_spectrum(max_iterations);
  // Under load the plates touch the particles next to them: linearise about that contact too
  // (within the bond gap tolerance, or 5% of a radius).
  e.deformed_walls = std::any_of(sc_.walls.begin(), sc_.walls.end(),
                                 [](const WallSpec& w) { return w.deformed_overlap; });
  e.wall_reach = sc_.material.bond.enabled ? std::max(sc_.material.bond.gap_tolerance, 0.05) : 0.05;
  e.loaded = e.deformed_walls ? lagged_spectrum(max_iterations, 1e-7, e.wall_reach) : e.at_rest;
  e.loaded_used = std::abs(e.loaded.dominant) > std::abs(e.at_rest.dominant);
  e.spectrum = e.loaded_used ? e.loaded : e.at_rest;
  e.spectral_radius = std::abs(e.spectrum.dominant);
  // Relaxed lagging maps an eigenvalue lambda to 1 - w (1 - lambda); the best w centres the
  // image of [lo, hi] on zero (at most 1: w > 1 would over-relax a spectrum that converges).
  e.lo = std::min(e.spectrum.dominant, e.spectrum.other_end);
  e.hi = std::max(e.spectrum.dominant, e.spectrum.other_end);
  const double lo = e.lo, hi = e.hi;
  e.omega = std::min(1.0, 2.0 / (2.0 - lo - hi));
  e.relaxed_factor = std::max(std::abs(1 - e.omega * (1 - lo)), std::abs(1 - e.omega * (1 - hi)));
  return e;
}

void Simulation::choose_scheme_automatically() {
  const double t0 = MPI_Wtime();
  SchemeChoice& c = choice_;
  char why[256];
  if (!sc_.material.deformable) {
    c.scheme = Scheme::lagged;
    c.relaxation = 1;
    c.reason = "rigid particles: there is no nonlocal strain iteration";
    return;
  }
  const StabilityEstimate e = stability_estimate();
  c.spectral_radius = e.spectral_radius;
  if (e.spectral_radius <= kAutoLaggedLimit) {
    c.scheme = Scheme::lagged;
    c.relaxation = 1;
    c.relaxed_factor = e.spectral_radius;
    std::snprintf(why, sizeof why, "rho(B) = %.4f <= %.2f: the lagged scheme converges",
                  e.spectral_radius, kAutoLaggedLimit);
  } else if (e.relaxed_factor <= kAutoRelaxedLimit) {
    c.scheme = Scheme::lagged;
    c.relaxation = e.omega;
    c.relaxed_factor = e.relaxed_factor;
    std::snprintf(
        why, sizeof why, "rho(B) = %.4f > %.2f, relaxation %.4f gives the factor %.4f <= %.2f",
        e.spectral_radius, kAutoLaggedLimit, e.omega, e.relaxed_factor, kAutoRelaxedLimit);
  } else {
    c.scheme = Scheme::converged;
    c.relaxation = 1;
    c.relaxed_factor = e.relaxed_factor;
    std::snprintf(why, sizeof why,
                  "rho(B) = %.4f > %.2f and the best relaxation %.4f gives the factor %.4f > %.2f",
                  e.spectral_radius, kAutoLaggedLimit, e.omega, e.relaxed_factor,
                  kAutoRelaxedLimit);
    make_converged_solver();
  }
  c.reason = why;
  sc_.lagged_relaxation = c.relaxation;
  c.seconds = global_max(comm_, MPI_Wtime() - t0);
}

}  // namespace ddem
