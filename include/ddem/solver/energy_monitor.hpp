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

/// Leapfrog's discrete energy balance of one particle, J: KE^{n+1} - h^2 |F^{n+1}|^2 / (2 m)
/// = KE^0 - h^2 |F^0|^2 / (2 m) + the trapezoidal work of the forces over the drifts. The last
/// half kick's share is paid by the next drift, so it is left out (else a run starting from
/// rest under a load would seem to create energy in its first step). free_force: the force
/// without its fixed components; h_over_m = h / m, h_over_inertia = h / I, which the kick has.
inline double balance_kinetic_energy_term(double m, double inertia, const Vec3& v, const Vec3& w,
                                          const Vec3& free_force, const Vec3& torque, double h,
                                          double h_over_m, double h_over_inertia) {
  return 0.5 * (m * norm2(v) + inertia * norm2(w) -
                h * (norm2(free_force) * h_over_m + norm2(torque) * h_over_inertia));
}

/// The force without its components that `fix` (FixMask) holds at zero.
inline Vec3 free_force(std::uint8_t fix, const Vec3& f) {
  return {(fix & fix_x) ? 0.0 : f.x, (fix & fix_y) ? 0.0 : f.y, (fix & fix_z) ? 0.0 : f.z};
}

/// The owned particles' balance terms are summed in this many partial sums, particle i in
/// sum i mod kBalanceLanes, then ((s0 + s1) + (s2 + s3)): the kick's order, whatever its target.
constexpr std::size_t kBalanceLanes = 4;

/// The balance summed over the owned particles, J, in the kick's order (a restart recomputes
/// what the last kick left, bit for bit).
inline double balance_kinetic_energy(const ParticleStore& p, double h) {
  double sum[kBalanceLanes] = {0, 0, 0, 0};
  for (std::size_t i = 0; i < p.n_owned; ++i) {
    const double m = p.mass[i], inertia = sphere_inertia(m, p.radius[i]);
    sum[i % kBalanceLanes] +=
        balance_kinetic_energy_term(m, inertia, p.v[i], p.w[i], free_force(p.fix[i], p.force[i]),
                                    p.torque[i], h, h / m, h / inertia);
  }
  return (sum[0] + sum[1]) + (sum[2] + sum[3]);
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
