#pragma once
// The instability monitor (paper-independent safeguard): an energy budget and a motion limit,
// tested once per step on values that travel in the step's single reduction (StepFlags).
//
// A passive system cannot hold more kinetic (+ particle strain) energy than it started with
// plus the work done on it; damping, friction and breakage only remove energy. A run whose
// energy exceeds `energy_factor` times that budget on two consecutive steps is creating energy:
// the integration or the lagged scheme has diverged. One step is not enough: near its limit the
// lagged scheme's start-up transient alternates from one step to the next, above the budget on
// every other step while it decays (a divergence stays above it); NaN stops at once.
#include <mpi.h>

#include <cstddef>
#include <string>

#include "ddem/core/particles.hpp"
#include "ddem/io/scenario.hpp"

namespace ddem {

/// What every step reduces over the ranks, in one message (sums of doubles).
struct StepFlags {
  double list_stale = 0;  ///< > 0: some rank's Verlet list is stale
  double too_fast = 0;    ///< > 0: some particle moved beyond the motion limit (or NaN)
  double energy = 0;      ///< kinetic + particle strain energy after the last step, J
  double work = 0;        ///< work of loads and walls since the last reduction, J
  double stop = 0;        ///< > 0: a rank was asked to stop
  double checkpoint = 0;  ///< > 0: a rank was asked to write a checkpoint
  /// Post: every member holds its sum over the ranks. One Allreduce (none on one rank).
  void reduce(MPI_Comm comm);
};
static_assert(sizeof(StepFlags) == 6 * sizeof(double));

/// Leapfrog's discrete energy balance of owned particle i, J: KE^{n+1} - h^2 |F^{n+1}|^2 / (2 m)
/// = KE^0 - h^2 |F^0|^2 / (2 m) + the trapezoidal work of the forces over the drifts. The last
/// half kick's share is paid by the next drift, so it is left out (else a run starting from
/// rest under a load would seem to create energy in its first step).
/// Inline: the second half kick calls it for every particle.
inline double balance_kinetic_energy(const ParticleStore& p, std::size_t i, double h) {
  const std::uint8_t fix = p.fix[i];
  const Vec3 f{(fix & fix_x) ? 0.0 : p.force[i].x, (fix & fix_y) ? 0.0 : p.force[i].y,
               (fix & fix_z) ? 0.0 : p.force[i].z};
  const double inertia = sphere_inertia(p.mass[i], p.radius[i]);
  return 0.5 * (p.mass[i] * norm2(p.v[i]) + inertia * norm2(p.w[i]) -
                h * h * (norm2(f) / p.mass[i] + norm2(p.torque[i]) / inertia));
}

class EnergyMonitor {
 public:
  /// This rank's terms, updated by the time loop.
  double kinetic_local = 0;        ///< kinetic energy of the owned particles after the last kick, J
  double strain_energy_local = 0;  ///< particle strain energy of the owned particles, J
  double work_local = 0;           ///< work of loads and walls since the last reduction, J
  double max_speed_local = 0;      ///< fastest owned particle during the last drift, m/s
  /// Global, the same on every rank.
  double energy_initial = 0;  ///< kinetic + elastic at t = 0, J
  double energy_input = 0;    ///< work of loads and walls so far, J

  /// This rank's contribution to the step's reduction (requests and list staleness are filled
  /// in by the caller).
  StepFlags local_flags(double dt, double rho_min, const InstabilitySpec& spec) const;
  /// After the reduction of a step: folds the work in. Returns false when the motion limit is
  /// exceeded, the energy is NaN, or the energy budget is exceeded on this step and the last.
  /// `step` false (a check of the state between steps, before a checkpoint): the same verdict
  /// for the current state, without counting it as a step.
  bool accept(const StepFlags& global, const MaterialSpec& m, const InstabilitySpec& spec,
              double rho_min, bool step = true);
  /// The largest energy a healthy run may hold, J.
  double bound(const MaterialSpec& m, const InstabilitySpec& spec, double rho_min) const;
  /// True when the last accept() failed on the energy budget (else the motion limit failed).
  bool energy_runaway() const { return energy_runaway_; }

 private:
  bool energy_runaway_ = false;
  bool over_last_ = false;  // the last step's energy exceeded the budget
  bool over_now_ = false;   // this step's
};

/// The diagnostic of a failed stability test: step, criterion, the three fastest particles over
/// all ranks and the likely causes. Collective (gathers the worst particles).
struct InstabilityReport {
  std::int64_t step = 0;
  double time = 0, dt = 0, dt_critical = 0;  ///< s
  double energy = 0, budget = 0;             ///< J
  bool energy_runaway = false, too_fast = false;
  bool lagged_deformable = false;  ///< the lagged DDEM scheme is in use
};
std::string instability_message(MPI_Comm comm, const ParticleStore& p, const InstabilityReport& r,
                                const Scenario& sc, double rho_min);

}  // namespace ddem
