// Global quantities of the current state: the time series (Diagnostics) and the critical time
// step estimate.
#include <algorithm>
#include <cmath>

#include "ddem/laws/timestep.hpp"
#include "ddem/parallel/collective.hpp"
#include "ddem/solver/simulation.hpp"
#include "ddem/solver/start_checks.hpp"

namespace ddem {

namespace {

// The sums Diagnostics needs, reduced in one message: named slots of one flat array (its
// layout is the order of the members; the wall forces follow the fixed part).
struct DiagnosticSums {
  explicit DiagnosticSums(std::size_t walls) : values(kFixed + 3 * walls + kCounts, 0.0) {}
  static constexpr std::size_t kFixed = 7, kCounts = 3;
  std::vector<double> values;
  double& kinetic() { return values[0]; }
  double& elastic() { return values[1]; }
  double& u_top() { return values[2]; }
  double& u_bottom() { return values[3]; }
  double& probe(int c) { return values[4 + static_cast<std::size_t>(c)]; }
  double& wall_force(std::size_t w, int c) {
    return values[kFixed + 3 * w + static_cast<std::size_t>(c)];
  }
  double& count(int c) { return values[values.size() - kCounts + static_cast<std::size_t>(c)]; }
  double& bonds_intact() { return count(0); }
  double& bonds_broken() { return count(1); }
  double& contacts_active() { return count(2); }
};

}  // namespace

Diagnostics Simulation::diagnostics() const {
  require_tally("diagnostics");
  Diagnostics d;
  d.time = time_;
  d.step = step_;
  for (const auto& l : loads_)
    d.applied_load += std::abs(l.spec.curve.at(time_)) * static_cast<double>(l.set.count);

  DiagnosticSums s(walls_.size());
  const MaterialSpec& m = sc_.material;
  for (std::size_t i = 0; i < p_.n_owned; ++i) {
    s.kinetic() += 0.5 * p_.mass[i] * norm2(p_.v[i]) +
                   0.5 * sphere_inertia(p_.mass[i], p_.radius[i]) * norm2(p_.w[i]);
    if (m.deformable)
      s.elastic() +=
          law::particle_strain_energy(sphere_volume(p_.radius[i]), p_.stress[i], p_.strain[i]);
    if (p_.gid[i] == probe_gid_) {
      const Vec3 u = p_.x[i] - p_.x0[i];
      s.probe(0) = u.x, s.probe(1) = u.y, s.probe(2) = u.z;
    }
  }
  const int ax = sc_.monitor.axis;
  for (auto i : top_local_) s.u_top() += p_.x[i][ax] - p_.x0[i][ax];
  for (auto i : bottom_local_) s.u_bottom() += p_.x[i][ax] - p_.x0[i][ax];
  const ContactStore& c = contacts_;
  double intact = 0;
  for (std::size_t k = 0; k < c.size(); ++k)  // each pair counted by the owner of its `a` side
    if (c.a[k] < p_.n_owned && c.state[k] == BondState::intact) intact += 1;
  // The springs' energy and the active pairs: the last pass's tally, over the same pairs.
  s.elastic() += tally_.elastic_energy;
  const double active = tally_.active;
  for (std::size_t w = 0; w < walls_.size(); ++w) {
    const Vec3& f = walls_[w].force_on_wall;
    s.wall_force(w, 0) = f.x, s.wall_force(w, 1) = f.y, s.wall_force(w, 2) = f.z;
  }
  add_wall_elastic_energy(walls_, p_, m.deformable, s.elastic());
  s.bonds_intact() = intact;
  s.bonds_broken() = static_cast<double>(breaks_.count);
  s.contacts_active() = active;
  global_sum_in_place(comm_, s.values.data(), s.values.size());
  double vmax = 0;
  for (std::size_t i = 0; i < p_.n_owned; ++i) vmax = std::max(vmax, norm(p_.v[i]));
  d.max_speed = global_max(comm_, vmax);

  d.kinetic = s.kinetic();
  d.elastic = s.elastic();
  if (top_set_ && bottom_set_)
    d.shortening = s.u_bottom() / static_cast<double>(bottom_set_->count) -
                   s.u_top() / static_cast<double>(top_set_->count);
  d.probe_u = {s.probe(0), s.probe(1), s.probe(2)};
  for (std::size_t w = 0; w < walls_.size(); ++w) {
    d.wall_force.push_back({s.wall_force(w, 0), s.wall_force(w, 1), s.wall_force(w, 2)});
    d.wall_travel.push_back(dot(walls_[w].point - walls_[w].spec.point, walls_[w].spec.normal));
  }
  d.solver_iterations = last_solve_.iterations;
  d.solver_linear_iterations = last_solve_.linear_iterations;
  d.solver_function_evals = last_solve_.function_evals;
  d.solver_residual = last_solve_.residual_norm;
  d.bonds_intact = static_cast<std::int64_t>(s.bonds_intact());
  d.bonds_broken = static_cast<std::int64_t>(s.bonds_broken());
  d.contacts_active = static_cast<std::int64_t>(s.contacts_active());
  return d;
}

double Simulation::estimate_critical_dt() {
  // Element counts: candidate pairs bound the contacts a particle can have until the next
  // rebuild; each wall may add one. Counted by the owner (which sees all of a particle's pairs)
  // and copied to the ghosts, so that the bound is the same on any number of ranks.
  std::vector<double> count(p_.size(), 0.0);
  const std::vector<std::uint32_t> pairs = contacts_.owned_pair_counts(p_);
  for (std::size_t i = 0; i < p_.n_owned; ++i)
    count[i] = static_cast<double>(pairs[i] + walls_.size());
  halo_.refresh_values(p_, count);
  const std::vector<int> nc(count.begin(), count.end());
  CriticalStepBound bound = critical_step_bound(p_, contacts_.a, contacts_.b, nc, sc_);
  double extremes[2] = {bound.lambda_max(), bound.beta_max()};
  global_max_in_place(comm_, extremes, 2);
  bound.merge(extremes[0], extremes[1]);
  return bound.critical();
}

}  // namespace ddem
