// The time loop: one step() that reads like the paper's algorithm, and its phases.
#include "ddem/solver/simulation.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include "ddem/parallel/collective.hpp"
#include "ddem/parallel/migration.hpp"

namespace ddem {

namespace {

// Adds the wall-clock time of its scope to one phase. Phases never nest: each scope below is
// closed before the next one opens.
class ScopedTimer {
 public:
  explicit ScopedTimer(double& sink) : sink_(sink), start_(MPI_Wtime()) {}
  ~ScopedTimer() { sink_ += MPI_Wtime() - start_; }
  ScopedTimer(const ScopedTimer&) = delete;
  ScopedTimer& operator=(const ScopedTimer&) = delete;

 private:
  double& sink_;
  double start_;
};

}  // namespace

// ---------------------------------------------------------------------------------------------
// The time step: velocity Verlet (kick-drift-kick) form of central differences.
void Simulation::step() {
  if (unstable()) return;
  {
    ScopedTimer t(times_.integrate);
    kick_and_drift();  // v^{n+1/2} from the forces of step n, then x^{n+1}
  }
  {
    ScopedTimer t(times_.halo);
    refresh_ghost_motion();  // ghost x, v, w (and the strains of the last update, if left)
  }
  {
    ScopedTimer t(times_.neighbor);
    if (!reduce_and_check()) return;  // run control, energy budget, list staleness
  }
  if (solver_) {
    ScopedTimer t(times_.solve);
    solve_strains();  // converged scheme: strains consistent with the forces of this step
    if (unstable()) return;
  }
  {
    ScopedTimer t(times_.contact);
    contact_forces();  // Eq. 8-21, deformed overlap Eq. 29-31 with the lagged strains (Eq. 37);
                       // in the same loop each particle's Eq. 4, 5 and stress Eq. 22
  }
  {
    ScopedTimer t(times_.wall);
    wall_pass();
  }
  {
    ScopedTimer t(times_.strain);
    update_strains();  // Eq. 24-26, used by the next step's contacts
  }
  // Ghost strains: nothing reads them before the next step's contact pass, so they travel with
  // the next step's motion (one message per neighbour rank and step instead of two).
  ghost_strains_stale_ = sc_.material.deformable;
  {
    ScopedTimer t(times_.loads);
    external_loads_and_damping();  // point loads, Eq. 6-7
  }
  {
    ScopedTimer t(times_.integrate);
    end_step();  // v^{n+1} (or with the next step's first half kick)
  }
  ++step_;
}

void Simulation::refresh_ghost_motion() {
  if (ghost_strains_stale_)
    halo_.refresh_motion_and_strain(p_);
  else
    halo_.refresh_motion(p_);
  ghost_strains_stale_ = false;
}

void Simulation::refresh_ghost_strains() {
  if (ghost_strains_stale_) halo_.refresh_strain(p_);
  ghost_strains_stale_ = false;
}

void Simulation::compute_forces() {
  complete_step();
  refresh_ghost_strains();
  contact_forces();
  wall_pass();
  update_strains();
  if (sc_.material.deformable) halo_.refresh_strain(p_);
  external_loads_and_damping();
}

namespace {

// The kick's loop. The divisions (h / m and h / I per particle and half kick, two more for the
// energy balance) ran one after another inside it: they now run four-wide over a chunk of
// particles first, and the balance reuses them (the integrate phase 12% cheaper on the 125k
// lattice; the rest is the loop's memory traffic). Each velocity gets the same operations as
// before (the same bits); the energy balance goes in balance_kinetic_energy's partial sums
// (lane i mod 4: its bits, so a restart recomputes them), the largest speed likewise, so that
// neither depends on the target. Two targets, no FMA, as the contact pass's kernels.
// The first half kick drifts each particle in the same loop (x += dt v, the drift's bits) and
// measures its move since the list's build (the Verlet test's, which then reads no position):
// one pass over the particles instead of three. A step's second half kick left to the next
// step (Simulation::tally_on_request()) runs in that step's pass, before its first half kick:
// both from the same force, v^{n+1} formed in registers with the energy of step n's end, so
// each velocity and the energy have the bits of the two passes.
// result: [0] the energy balance (EndOfStep), [1] the largest squared speed and [2] squared
// move (FirstHalf).
enum class Kick { first_half, end_of_step, end_then_first_half };

template <Kick K>
[[gnu::noinline, gnu::target_clones("avx2", "default")]] void kick_particles(
    std::size_t n, double h, const double* __restrict mass, const double* __restrict radius,
    const std::uint8_t* __restrict fix, const Vec3* __restrict force, const Vec3* __restrict torque,
    Vec3* __restrict v, Vec3* __restrict w, double* __restrict result, double dt = 0,
    Vec3* __restrict x = nullptr, const Vec3* __restrict x_build = nullptr) {
  constexpr bool EndOfStep = K != Kick::first_half, FirstHalf = K != Kick::end_of_step;
  constexpr std::size_t chunk = 256, lanes = kBalanceLanes;
  static_assert(chunk % lanes == 0 && lanes == 4);
  double h_over_m[chunk], h_over_inertia[chunk];
  double sum[lanes] = {0, 0, 0, 0}, vmax[lanes] = {0, 0, 0, 0}, move[lanes] = {0, 0, 0, 0};
  for (std::size_t i0 = 0; i0 < n; i0 += chunk) {
    const std::size_t count = std::min(chunk, n - i0);
    for (std::size_t q = 0; q < count; ++q) {
      h_over_m[q] = h / mass[i0 + q];
      h_over_inertia[q] = h / sphere_inertia(mass[i0 + q], radius[i0 + q]);
    }
    for (std::size_t q = 0; q < count; ++q) {
      const std::size_t i = i0 + q;
      const double hm = h_over_m[q], hi = h_over_inertia[q];
      const std::uint8_t fx = fix[i];
      const Vec3 f = force[i], t = torque[i];
      Vec3 vi = v[i], wi = w[i];
      const auto half_kick = [&] {
        vi.x = (fx & fix_x) ? 0.0 : vi.x + hm * f.x;
        vi.y = (fx & fix_y) ? 0.0 : vi.y + hm * f.y;
        vi.z = (fx & fix_z) ? 0.0 : vi.z + hm * f.z;
        wi = wi + hi * t;
      };
      const std::size_t lane = q % lanes;  // chunk is a multiple of lanes: lane = i mod 4
      if constexpr (EndOfStep) {
        half_kick();
        const double m = mass[i];
        sum[lane] += balance_kinetic_energy_term(m, sphere_inertia(m, radius[i]), vi, wi,
                                                 free_force(fx, f), t, h, hm, hi);
      }
      if constexpr (FirstHalf) {
        half_kick();
        const double s2 = norm2(vi);
        // Written so that a NaN, once seen, stays (a later finite value must not replace it).
        vmax[lane] =
            (s2 > vmax[lane] || std::isnan(s2)) && !std::isnan(vmax[lane]) ? s2 : vmax[lane];
        const Vec3 xi = x[i] + dt * vi;
        x[i] = xi;
        const double m2 = norm2(xi - x_build[i]);
        move[lane] = m2 > move[lane] ? m2 : move[lane];  // a NaN is left to the speed test
      }
      v[i] = vi;
      w[i] = wi;
    }
  }
  if constexpr (EndOfStep) result[0] = (sum[0] + sum[1]) + (sum[2] + sum[3]);
  if constexpr (FirstHalf) {
    double m = 0, d = 0;
    for (const double s : vmax) m = (s > m || std::isnan(s)) && !std::isnan(m) ? s : m;
    for (const double s : move) d = s > d ? s : d;
    result[1] = m;
    result[2] = d;
  }
}

}  // namespace

void Simulation::kick_and_drift() {
  const double h = 0.5 * dt_;
  // A list built for fewer particles has no build position for some: it is stale whatever they
  // moved (VerletTracker::stale_after), and the moves are measured against zeros.
  const Vec3* x_build = tracker_.build_positions(p_.n_owned);
  std::vector<Vec3> none;
  if (!x_build) x_build = (none = std::vector<Vec3>(p_.n_owned)).data();
  double result[3] = {0, 0, 0};
  auto* kernel = end_kick_pending_ ? &kick_particles<Kick::end_then_first_half>
                                   : &kick_particles<Kick::first_half>;
  kernel(p_.n_owned, h, p_.mass.data(), p_.radius.data(), p_.fix.data(), p_.force.data(),
         p_.torque.data(), p_.v.data(), p_.w.data(), result, dt_, p_.x.data(), x_build);
  if (end_kick_pending_) monitor_.kinetic_local = result[0];  // the energy of the last step's end
  end_kick_pending_ = false;
  monitor_.max_speed_local = std::sqrt(result[1]);  // NaN if any velocity is NaN
  max_move2_ = result[2];
  time_ += dt_;
  for (auto& w : walls_) w.point = w.spec.point + time_ * w.spec.velocity;
}

void Simulation::kick_end_of_step() {
  double result[3] = {0, 0, 0};
  kick_particles<Kick::end_of_step>(p_.n_owned, 0.5 * dt_, p_.mass.data(), p_.radius.data(),
                                    p_.fix.data(), p_.force.data(), p_.torque.data(), p_.v.data(),
                                    p_.w.data(), result);
  monitor_.kinetic_local = result[0];  // the second half kick gives the energy of the step's end
  end_kick_pending_ = false;
}

void Simulation::end_step() {
  // Under tally_on_request() a step whose outputs nobody reads (no tally formed) leaves its
  // second half kick to the next step's pass (kick_and_drift): one pass over the particles
  // instead of two.
  if (tally_fresh_)
    kick_end_of_step();
  else
    end_kick_pending_ = true;
}

void Simulation::complete_step() {
  if (end_kick_pending_) kick_end_of_step();
}

void Simulation::require_complete_step(const char* what) const {
  if (end_kick_pending_)
    throw std::logic_error(std::string("Simulation::") + what +
                           ": the last step left its second half kick to the next one (no "
                           "tally was requested for it); with tally_on_request(), call "
                           "request_tally() before the steps whose state is read");
}

bool Simulation::reduce_and_check() {
  // One small reduction per step: list staleness, the previous step's speed flag and energy,
  // external work, and the run-control requests posted since the last step.
  StepFlags flags = monitor_.local_flags(dt_, rho_min_, sc_.instability);
  flags.list_stale = tracker_.stale_after(max_move2_, p_) ? 1.0 : 0.0;
  flags.stop = (posted_ & request_stop) ? 1.0 : 0.0;
  flags.checkpoint = (posted_ & request_checkpoint) ? 1.0 : 0.0;
  flags.reduce(comm_);
  posted_ = 0;
  monitor_.work_local = 0;
  monitor_.energy_input += flags.work;
  requests_ =
      (flags.stop > 0 ? request_stop : 0u) | (flags.checkpoint > 0 ? request_checkpoint : 0u);
  if (!monitor_.accept(flags, sc_.material, sc_.instability, rho_min_)) {
    report_instability(flags.energy, flags.too_fast > 0);
    return false;
  }
  update_neighbors(flags.list_stale > 0);
  return true;
}

bool Simulation::healthy() {
  if (unstable()) return false;
  complete_step();
  StepFlags flags = monitor_.local_flags(dt_, rho_min_, sc_.instability);
  flags.work = 0;  // folded in by the next step, not here
  flags.reduce(comm_);
  if (monitor_.accept(flags, sc_.material, sc_.instability, rho_min_, false)) return true;
  report_instability(flags.energy, flags.too_fast > 0);
  return false;
}

void Simulation::report_instability(double energy, bool too_fast) {
  InstabilityReport r;
  r.step = step_;
  r.time = time_;
  r.dt = dt_;
  r.dt_critical = dt_critical_;
  r.energy = energy;
  r.budget = monitor_.energy_initial + monitor_.energy_input;
  r.energy_runaway = monitor_.energy_runaway();
  r.too_fast = too_fast;
  r.lagged_deformable = lagged_deformable();
  instability_ = ddem::instability_message(comm_, p_, r, sc_, rho_min_);
}

void Simulation::update_neighbors(bool list_stale) {
  if (Rebalancer::periodic_due(sc_.partition, size_, step_)) {
    repartition();  // rebuilds as well
  } else if (list_stale) {
    rebuild(contacts_.history(p_));
    if (rebalancer_.worth_repartitioning(comm_, sc_.partition, p_, contacts_)) repartition();
  }
}

double Simulation::ghost_range(double strain_margin) const {
  return search_distance(rho_max_, rho_max_, strain_margin, skin_);
}

std::vector<CandidatePair> Simulation::candidate_pairs(double margin) const {
  const auto per = static_cast<std::size_t>(sc_.neighbor.max_pairs_per_particle);
  const std::size_t cap = per * p_.size();  // n (n - 1) / 2 < 256 n up to n = 513
  bool overflow = false;
  std::vector<CandidatePair> pairs = find_candidate_pairs(p_, margin, skin_, cap, &overflow);
  // The largest list that overflowed, over all ranks (0: none did).
  const double worst = global_max(comm_, overflow ? static_cast<double>(p_.size()) : 0.0);
  if (worst > 0) {
    std::ostringstream msg;
    msg << sc_.where("neighbor.max_pairs_per_particle")
        << ": key 'neighbor.max_pairs_per_particle': a rank holding " << worst
        << " particles has more than " << per << " x " << worst << " candidate pairs at step "
        << step_
        << ", expected at most that (particles piled on each other, or radii far apart with a "
           "large skin?); raise neighbor.max_pairs_per_particle if the specimen is right "
           "(docs/scenario.md, \"Limits\")";
    if (neighbor_skin_raised())
      msg << "; the skin is " << skin_ << " m, raised from neighbor.skin to reach key "
          << "'material.bond.gap_tolerance' " << sc_.material.bond.gap_tolerance
          << " (pairs up to that gap are bonded): a smaller tolerance keeps the list short";
    throw InputError(msg.str());
  }
  return pairs;
}

void Simulation::rebuild(std::vector<ContactRecord> carried) {
  double margin = 0;
  if (sc_.material.deformable) {
    double eps = 0;
    for (std::size_t i = 0; i < p_.n_owned; ++i) eps = std::max(eps, frobenius(p_.strain[i]));
    // Headroom so that a slowly growing strain does not force a rebuild every step.
    margin = std::max(sc_.neighbor.strain_margin, 1.5 * global_max(comm_, eps));
  }
  halo_.build(p_, ghost_range(margin));
  ghost_strains_stale_ = false;  // the build copies them
  contacts_.rebuild(p_, candidate_pairs(margin), std::move(carried));
  tracker_.record(p_, skin_, margin, sc_.material.deformable);
  pass_.prepare(p_, contacts_);  // damping coefficients depend only on the pair's masses
  ++rebuilds_;
}

double Simulation::load_imbalance() const {
  return Rebalancer::load_imbalance(comm_, p_, contacts_);
}

void Simulation::repartition() {
  complete_step();
  migrate_to(rebalancer_.destinations(comm_, p_, contacts_, n_global_, halo_));
  rebalancer_.mark_partitioned();
}

void Simulation::migrate(const std::vector<int>& new_owner) {
  complete_step();
  std::vector<int> destination(p_.n_owned);
  for (std::size_t i = 0; i < p_.n_owned; ++i)
    destination[i] = new_owner[static_cast<std::size_t>(p_.gid[i])];
  migrate_to(destination);
}

void Simulation::migrate_to(const std::vector<int>& destination) {
  // A leaving particle takes the histories of its pairs and its wall springs along. The ghosts
  // are still there (migrate_particles drops them after collecting): a record names both ends
  // by their global ids.
  const ContactAdjacency adj(p_, contacts_);
  const auto collect = [&](std::size_t i, TravellingHistories& out) {
    for (auto e = adj.offset[i]; e < adj.offset[i + 1]; ++e) {
      const auto k = adj.contact[e];
      if (contacts_.has_history(k)) out.contacts.push_back(contacts_.record(p_, k));
    }
    for (std::size_t w = 0; w < walls_.size(); ++w) {
      const auto it = walls_[w].spring.find(p_.gid[i]);
      if (it == walls_[w].spring.end()) continue;
      out.wall_springs.push_back({static_cast<std::int32_t>(w), p_.gid[i], it->second});
      walls_[w].spring.erase(it);
    }
  };
  // What stays is taken now: the records name particles by gid, the topology by local index.
  std::vector<ContactRecord> carried = contacts_.history(p_);
  const TravellingHistories arrived = migrate_particles(comm_, p_, destination, collect);
  carried.insert(carried.end(), arrived.contacts.begin(), arrived.contacts.end());
  for (const WallSpringRecord& s : arrived.wall_springs)
    walls_[static_cast<std::size_t>(s.wall)].spring[s.gid] = s.spring;
  locate_sets();
  rebuild(std::move(carried));
  rebalancer_.report(comm_, p_, contacts_, step_);
}

void Simulation::contact_forces() {
  // A checkpoint or a stop decided at this step's reduction writes the particle sums too.
  const bool tally = tally_every_step_ || tally_requested_ || requests_ != 0;
  tally_requested_ = false;
  tally_fresh_ = tally;
  const PassRecords records{tally ? &tally_ : nullptr, keep_results_ ? &results_ : nullptr};
  // What this step's pass forms besides forces and moments (ContactPass::run's Count and Stress,
  // decided by the same records), for the wall pass.
  count_sums_ = records.any();
  stress_sums_ = sc_.material.deformable || count_sums_;
  if (commit_from_guess_) {  // the converged scheme's affine steps (solve_strains)
    commit_from_guess_ = false;
    pass_.finish_provisional(p_, contacts_, clock(), breaks_, strain_x0_, adjacency(), records);
    ++commits_from_guess_;
    return;
  }
  // Separate instantiations so that the rigid loop carries no DDEM work at all.
  if (sc_.material.deformable)
    pass_.compute<true, true>(p_, contacts_, clock(), breaks_, records);
  else
    pass_.compute<false, true>(p_, contacts_, clock(), breaks_, records);
}

void Simulation::require_tally(const char* what) const {
  if (!tally_fresh_)
    throw std::logic_error(std::string("Simulation::") + what +
                           ": the last contact pass formed no pair tally; with "
                           "tally_on_request(), call request_tally() before that step");
}

void Simulation::wall_pass() {
  wall_forces<true>(walls_, p_, dt_, sc_.material.deformable, stress_sums_, count_sums_);
}

void Simulation::external_loads_and_damping() {
  // Work over the drift just made, x^{n+1} - x^n = dt v^{n+1/2}, with the mean of the loads at
  // both ends (for the instability check's energy budget).
  double work = 0;
  for (const auto& l : loads_) {
    const Vec3 f = l.spec.curve.at(time_) * l.spec.direction;
    const Vec3 f_mean = 0.5 * (f + l.spec.curve.at(time_ - dt_) * l.spec.direction);
    for (auto i : l.local) {
      p_.force[i] += f;
      work += dot(f_mean, p_.v[i]);
    }
  }
  // A moving wall works on the particles with the opposite of the force they exert on it.
  for (const auto& w : walls_) work -= dot(w.force_on_wall, w.spec.velocity);
  monitor_.work_local += dt_ * work;
  const DampingSpec& d = sc_.damping;
  if (d.alpha_t == 0.0 && d.alpha_r == 0.0) return;
  for (std::size_t i = 0; i < p_.n_owned; ++i) {
    p_.force[i] += law::nonviscous_damping(d.alpha_t, p_.force[i], p_.v[i]);
    p_.torque[i] += law::nonviscous_damping(d.alpha_r, p_.torque[i], p_.w[i]);
  }
}

micro::AverageStress Simulation::average_stress(double volume) const {
  require_tally("average_stress");
  return micro::average_stress(comm_, p_, tally_.branch_stress, volume);
}

}  // namespace ddem
