#include "ddem/solver/energy_monitor.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
#include <sstream>
#include <vector>

#include "ddem/analysis/lattice_limit.hpp"
#include "ddem/parallel/collective.hpp"

namespace ddem {

void StepFlags::reduce(MPI_Comm comm) {
  global_sum_in_place(comm, &list_stale, sizeof(StepFlags) / sizeof(double));
}

StepFlags EnergyMonitor::local_flags(double dt, double rho_min, const InstabilitySpec& spec) const {
  StepFlags f;
  const double motion_limit = spec.max_step_motion * rho_min;
  f.too_fast = max_speed_local * dt <= motion_limit ? 0.0 : 1.0;  // also catches NaN
  f.energy = kinetic_local + strain_energy_local;
  f.work = work_local;
  return f;
}

double EnergyMonitor::bound(const MaterialSpec& m, const InstabilitySpec& spec,
                            double rho_min) const {
  // A factor above 1 absorbs the integration error, and a floor (one contact compressed by 1e-4
  // of the smallest radius) keeps a run that starts at rest from tripping on round-off.
  const double floor = 0.5 * m.kn * (1e-4 * rho_min) * (1e-4 * rho_min);
  // energy_factor .inf switches the check off (inf times a zero budget would be NaN).
  if (std::isinf(spec.energy_factor)) return std::numeric_limits<double>::infinity();
  return spec.energy_factor * std::max(0.0, energy_initial + energy_input) + floor;
}

bool EnergyMonitor::accept(const StepFlags& global, const MaterialSpec& m,
                           const InstabilitySpec& spec, double rho_min, bool step) {
  const bool over = !(global.energy <= bound(m, spec, rho_min));  // NaN counts as over
  if (step) {
    over_last_ = over_now_;
    over_now_ = over;
  }
  energy_runaway_ = std::isnan(global.energy) || (over && over_last_);
  return !energy_runaway_ && !(global.too_fast > 0);
}

namespace {

struct Worst {
  double speed, gid, x, y, z;
};

// The kWorst fastest particles over all ranks (NaN first, ties by id).
std::vector<Worst> fastest_particles(MPI_Comm comm, const ParticleStore& p, int count) {
  std::vector<Worst> mine;
  for (std::size_t i = 0; i < p.n_owned; ++i) {
    const double sp = norm(p.v[i]);
    mine.push_back({std::isfinite(sp) ? sp : std::numeric_limits<double>::infinity(),
                    static_cast<double>(p.gid[i]), p.x[i].x, p.x[i].y, p.x[i].z});
  }
  const auto faster = [](const Worst& l, const Worst& r) {
    return l.speed != r.speed ? l.speed > r.speed : l.gid < r.gid;
  };
  std::sort(mine.begin(), mine.end(), faster);
  mine.resize(static_cast<std::size_t>(count), Worst{-1, -1, 0, 0, 0});
  std::vector<Worst> all = all_gather_equal(comm, mine);
  std::sort(all.begin(), all.end(), faster);
  return all;
}

// The convergence criterion of the lagged scheme that applies to this specimen: the closed form
// of an infinite lattice of its type, or `ddem stability`'s rho(B) for any other specimen.
std::string lagged_criterion(const Scenario& sc, double rho_min) {
  const MaterialSpec& m = sc.material;
  const std::string file = sc.file.empty() ? "SCENARIO.yaml" : sc.file;
  std::ostringstream msg;
  msg << "the lagged DDEM scheme beyond its convergence limit (Eq. 39: the spectral radius "
         "rho(B) of its iteration matrix must be below 1): ";
  const std::optional<LatticeBonding> bonding =
      sc.specimen.lattice ? std::optional(lattice_bonding(sc)) : std::nullopt;
  if (bonding && has_closed_form(*bonding)) {
    const LatticeSpec& l = *sc.specimen.lattice;
    const LatticeBonding& b = *bonding;
    const double r = lattice_spectral_radius(b, m.kn, m.E_p, m.nu_p, rho_min);
    msg << "for an infinite " << lattice_description(b) << " lattice of radius " << rho_min
        << " m, rho(B) = " << lattice_limit_formula(b) << " = " << r << ", stable for k_n / "
        << "(E_p rho) < " << lattice_x_limit(b, m.nu_p) << " at nu_p = " << m.nu_p;
    if (l.jitter > 0 || l.radius_variation > 0) msg << " (only a guide for a randomised lattice)";
    msg << "; a finite specimen stays a little below it, walls add to it: `ddem stability " << file
        << "` computes rho(B) of this one";
  } else if (bonding) {
    msg << "no closed form is tabled for a " << lattice_description(*bonding)
        << " lattice; `ddem stability " << file << "` computes its rho(B)";
  } else {
    msg << "no closed form applies to a specimen that is not a lattice (Eq. B16 holds for a "
           "simple cubic one only); `ddem stability "
        << file << "` computes its rho(B)";
  }
  msg << "; lagged.relaxation or scheme: converged lift the limit";
  return msg.str();
}

}  // namespace

std::string instability_message(MPI_Comm comm, const ParticleStore& p, const InstabilityReport& r,
                                const Scenario& sc, double rho_min) {
  constexpr int kWorst = 3;
  const std::vector<Worst> all = fastest_particles(comm, p, kWorst);
  std::ostringstream msg;
  msg << "unstable at step " << r.step << " (t = " << r.time << " s): ";
  if (r.energy_runaway)
    msg << "kinetic " << (sc.material.deformable ? "+ particle strain energy " : "energy ")
        << r.energy << " J exceeds " << sc.instability.energy_factor
        << " x (initial energy + work of loads and walls = " << r.budget
        << " J) on this step and the last: the integration is creating energy";
  if (r.energy_runaway && r.too_fast) msg << "; ";
  if (r.too_fast)
    msg << "a particle moves more than " << sc.instability.max_step_motion
        << " x the smallest radius (" << rho_min << " m) per step";
  msg << ". Fastest particles:";
  for (int k = 0; k < kWorst && k < static_cast<int>(all.size()); ++k) {
    if (all[k].gid < 0) break;
    msg << (k ? "," : "") << " id " << static_cast<long long>(all[k].gid) << " at (" << all[k].x
        << ", " << all[k].y << ", " << all[k].z << ") m, speed " << all[k].speed << " m/s";
  }
  msg << ". Likely causes: the time step (dt = " << r.dt << " s, critical estimate "
      << r.dt_critical << " s; lower time.safety or time.dt)";
  if (r.lagged_deformable) msg << ", or " << lagged_criterion(sc, rho_min);
  return msg.str();
}

}  // namespace ddem
