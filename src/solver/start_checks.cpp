#include "ddem/solver/start_checks.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace ddem {

WorstOverlap worst_initial_overlap(const ParticleStore& p, const std::vector<std::uint32_t>& a,
                                   const std::vector<std::uint32_t>& b) {
  WorstOverlap worst;
  for (std::size_t k = 0; k < a.size(); ++k) {
    const auto i = a[k], j = b[k];
    if (i >= p.n_owned) continue;
    const double overlap =
        (p.radius[i] + p.radius[j] - norm(p.x[j] - p.x[i])) / std::min(p.radius[i], p.radius[j]);
    if (overlap > worst.value) worst = {overlap, p.gid[i], p.gid[j]};
  }
  return worst;
}

void check_initial_overlap(const Scenario& sc, const WorstOverlap& worst) {
  if (!(worst.value > sc.specimen.max_overlap)) return;
  std::ostringstream msg;
  msg << sc.where("specimen.max_overlap") << ": key 'specimen.max_overlap': particles "
      << worst.gid_a << " and " << worst.gid_b << " overlap by " << worst.value
      << " of the smaller radius at t = 0, expected at most " << sc.specimen.max_overlap
      << " (duplicated particles, or radii and positions in different units?)";
  throw InputError(msg.str());
}

CriticalStepBound critical_step_bound(const ParticleStore& p, const std::vector<std::uint32_t>& a,
                                      const std::vector<std::uint32_t>& b,
                                      const std::vector<int>& count, const Scenario& sc) {
  CriticalStepBound bound;
  for (std::size_t k = 0; k < a.size(); ++k) {
    const auto i = a[k], j = b[k];
    const law::ContactParams prm = pair_contact_params(sc.material, p.mass[i], p.mass[j]);
    bound.add_pair(prm.kn, prm.kt, prm.cn, prm.ct, p.mass[i], std::max(count[i], 1), p.mass[j],
                   std::max(count[j], 1));
  }
  for (const WallSpec& ws : sc.walls)
    for (std::size_t i = 0; i < p.n_owned; ++i) {
      const double m = p.mass[i];
      bound.add_wall(ws.kn, ws.kt, ws.xi_n * law::critical_damping_wall(m, ws.kn),
                     ws.kt > 0 ? ws.xi_t * law::critical_damping_wall(m, ws.kt) : 0.0, m,
                     std::max(count[i], 1));
    }
  return bound;
}

double run_time_step(const Scenario& sc, double dt_critical) {
  if (!std::isfinite(dt_critical) && sc.time.dt == 0.0)
    throw InputError(sc.where("time.dt") +
                     ": key 'time.dt': expected a number, got auto, but there is no "
                     "contact or wall spring at t = 0 to estimate a time step from");
  if (sc.time.dt == 0.0) return sc.time.safety * dt_critical;
  if (sc.time.dt > dt_critical && !sc.time.force_dt) {
    std::ostringstream msg;
    msg << sc.where("time.dt") << ": key 'time.dt': expected at most the critical time step "
        << dt_critical << " s (central differences with contact damping, docs/physics.md), got "
        << sc.time.dt << " s; set time.force_dt: true to run anyway";
    throw InputError(msg.str());
  }
  return sc.time.dt;
}

}  // namespace ddem
