#include "ddem/run/runner.hpp"

#include <sys/resource.h>

#include <algorithm>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>

#include "ddem/io/broken_bonds.hpp"
#include "ddem/io/checkpoint.hpp"
#include "ddem/io/output.hpp"
#include "ddem/parallel/collective.hpp"
#include "ddem/run/run_directory.hpp"
#include "ddem/run/uniaxial.hpp"
#include "io/text_file.hpp"

namespace ddem {

namespace {

// End of the first load curve's ramp: the last time its value changes. The paper's
// quasi-static check looks at the second half of the loading.
double ramp_end(const Scenario& sc) {
  double t_end = 0;
  for (const auto& l : sc.loads) {
    const auto& pts = l.curve.points;
    for (std::size_t k = 1; k < pts.size(); ++k)
      if (pts[k].second != pts[k - 1].second) t_end = std::max(t_end, pts[k].first);
  }
  return t_end;
}

std::vector<std::string> series_columns(const Scenario& sc) {
  std::vector<std::string> cols = {
      "time", "step", "applied_load", "shortening", "probe_ux", "probe_uy", "probe_uz",
      "kinetic_energy", "elastic_energy", "energy_ratio", "bonds_intact", "bonds_broken",
      "contacts", "max_speed", "wall_time",
      // converged scheme, the step of this row (zeros for the lagged scheme)
      "solver_iterations", "solver_linear_iterations", "solver_function_evals", "solver_residual"};
  for (const auto& w : sc.walls)
    for (const char* q : {"_fx", "_fy", "_fz", "_travel"}) cols.push_back(w.name + q);
  return cols;
}

std::vector<double> series_row(const Diagnostics& d, double wall) {
  const double ratio = d.elastic > 0 ? d.kinetic / d.elastic : 0.0;
  std::vector<double> row = {d.time,
                             static_cast<double>(d.step),
                             d.applied_load,
                             d.shortening,
                             d.probe_u.x,
                             d.probe_u.y,
                             d.probe_u.z,
                             d.kinetic,
                             d.elastic,
                             ratio,
                             static_cast<double>(d.bonds_intact),
                             static_cast<double>(d.bonds_broken),
                             static_cast<double>(d.contacts_active),
                             d.max_speed,
                             wall,
                             static_cast<double>(d.solver_iterations),
                             static_cast<double>(d.solver_linear_iterations),
                             static_cast<double>(d.solver_function_evals),
                             d.solver_residual};
  for (std::size_t w = 0; w < d.wall_force.size(); ++w) {
    row.push_back(d.wall_force[w].x);
    row.push_back(d.wall_force[w].y);
    row.push_back(d.wall_force[w].z);
    row.push_back(d.wall_travel[w]);
  }
  return row;
}

void print_partition(const std::pair<std::int64_t, PartitionReport>& event, bool initial) {
  const PartitionReport& pr = event.second;
  std::printf("  %s at step %lld: edge cut %lld, imbalance %.3f (max/mean work)\n",
              initial ? "METIS partition" : "METIS repartition",
              static_cast<long long>(event.first), static_cast<long long>(pr.edge_cut),
              pr.imbalance);
  std::printf("    owned per rank:");
  for (auto n : pr.owned_per_rank) std::printf(" %lld", static_cast<long long>(n));
  std::printf("\n    ghosts per rank:");
  for (auto n : pr.ghost_per_rank) std::printf(" %lld", static_cast<long long>(n));
  std::printf("\n");
}

std::string format_duration(double s) {
  char buf[32];
  if (!(s < 3.6e8))  // beyond 100,000 hours (or not a number): no int conversion
    std::snprintf(buf, sizeof buf, "%.3gh", s / 3600);
  else if (s < 60)
    std::snprintf(buf, sizeof buf, "%.0fs", s);
  else if (s < 3600)
    std::snprintf(buf, sizeof buf, "%dm%02ds", int(s) / 60, int(s) % 60);
  else
    std::snprintf(buf, sizeof buf, "%dh%02dm", int(s) / 3600, (int(s) % 3600) / 60);
  return buf;
}

// The signal that asked the run to stop (0: none). Set by the handler, read by the time loop.
volatile std::sig_atomic_t g_stop_signal = 0;

// Whether install_stop_handlers_early() ran: then a signal of the start-up is kept.
volatile std::sig_atomic_t g_early_handlers = 0;

extern "C" void remember_stop_signal(int signo) { g_stop_signal = signo; }

void install_stop_handlers(struct sigaction* old_term, struct sigaction* old_usr1) {
  struct sigaction sa {};
  sa.sa_handler = remember_stop_signal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGTERM, &sa, old_term);
  sigaction(SIGUSR1, &sa, old_usr1);
}

// Installs the stop handlers for one run and restores the previous ones afterwards. A signal
// remembered since install_stop_handlers_early() stays: the run stops after its first step.
class StopSignals {
 public:
  explicit StopSignals(bool enable) : enabled_(enable) {
    if (!(enabled_ && g_early_handlers)) g_stop_signal = 0;
    if (!enabled_) return;
    install_stop_handlers(&old_term_, &old_usr1_);
  }
  ~StopSignals() {
    if (!enabled_) return;
    sigaction(SIGTERM, &old_term_, nullptr);
    sigaction(SIGUSR1, &old_usr1_, nullptr);
  }
  StopSignals(const StopSignals&) = delete;
  StopSignals& operator=(const StopSignals&) = delete;

 private:
  bool enabled_;
  struct sigaction old_term_ {
  }, old_usr1_{};
};

const char* signal_name(int signo) {
  return signo == SIGTERM ? "SIGTERM" : signo == SIGUSR1 ? "SIGUSR1" : "a signal";
}

}  // namespace

void install_stop_handlers_early() {
  install_stop_handlers(nullptr, nullptr);
  g_early_handlers = 1;
}

std::string checkpoint_path(const Scenario& sc) {
  const std::filesystem::path file(sc.checkpoint.file);
  return file.is_absolute() ? file.string()
                            : (std::filesystem::path(sc.output.directory) / file).string();
}

namespace {

/// The scheme that runs; for `scheme: auto` the choice, rho(B) and why.
std::string scheme_description(const Simulation::SchemeChoice& c) {
  const std::string name = to_string(c.scheme);
  if (!c.switched_from.empty())
    return name + " (from step " + std::to_string(c.switched_at_step) +
           ", the restart's; the checkpoint's run used the " + c.switched_from + " scheme)";
  if (!c.automatic) return name;
  char text[512];
  if (c.scheme == Scheme::lagged && c.relaxation != 1.0)
    std::snprintf(text, sizeof text, "auto: lagged with relaxation %.6g (%s; estimate %.2f s)",
                  c.relaxation, c.reason.c_str(), c.seconds);
  else
    std::snprintf(text, sizeof text, "auto: %s (%s; estimate %.2f s)", name.c_str(),
                  c.reason.c_str(), c.seconds);
  return text;
}

/// The resolved scenario: the run id line, the scenario, its `provenance:` section (which the
/// scenario reader ignores).
std::string resolved_text(const Scenario& sc, const std::string& run_id, const Provenance& prov) {
  return "# ddem run id: " + run_id + "\n" + sc.resolved_yaml + provenance_yaml(prov);
}

/// Empty if the reference values are for the time the run ended at (the run's last step is the
/// first at or after reference.time; no reference time: always), else why they are not
/// compared.
std::string reference_elsewhere(const ReferenceSpec& ref, double time, double dt) {
  if (!ref.time) return {};
  const double t_ref = *ref.time, slack = 1e-9 * t_ref;
  if (time >= t_ref - slack && time < t_ref + dt - slack) return {};
  char text[128];
  std::snprintf(text, sizeof text,
                time < t_ref ? "reference at t=%g s not reached"
                             : "reference is for t=%g s, not compared at the end",
                t_ref);
  return text;
}

/// The most steps a run may have: step numbers stay exact in the doubles of series.csv and far
/// from the int64 range (docs/scenario.md, "Limits").
constexpr double kMaxSteps = 1e15;

/// The number of steps to t = time.end at `dt`; InputError if it overflows the limit.
std::int64_t step_count(const Scenario& sc, double dt) {
  const double steps = std::ceil(sc.time.end / dt - 1e-9);
  if (!(steps <= kMaxSteps)) {
    std::ostringstream msg;
    msg << sc.where("time.end") << ": keys 'time.end' and 'time.dt': time.end " << sc.time.end
        << " s at dt " << dt << " s is " << steps << " steps, expected at most " << kMaxSteps
        << " steps";
    throw InputError(msg.str());
  }
  return std::max<std::int64_t>(0, static_cast<std::int64_t>(steps));
}

/// Collective: rank 0 checks the output paths, the directory's lock and whose files it holds
/// (writing nothing); InputError on every rank with rank 0's message.
void check_output_directory(MPI_Comm comm, const Scenario& sc, const DirectoryClaim& claim) {
  std::string error;
  if (rank_of(comm) == 0) {
    error = output_path_error(sc);
    if (error.empty()) error = lock_error(sc.output.directory);
    if (error.empty()) error = ownership_error(sc, claim);
  }
  error = broadcast_error(comm, std::move(error));
  if (!error.empty()) throw InputError(error);
}

/// The run id every rank uses: a restart's is its checkpoint's, a fresh run's rank 0's new one.
std::string agreed_run_id(MPI_Comm comm, const RunOptions& options) {
  if (options.restart && !options.restart->run_id.empty()) return options.restart->run_id;
  return broadcast_error(comm, rank_of(comm) == 0 ? new_run_id() : std::string());
}

/// Collective, after every check: rank 0 locks the output directory (creating it), checks again
/// under the lock whose files it holds, removes an earlier run's files if asked to, and writes
/// the resolved scenario with the run id. InputError on every rank if any of it fails.
void claim_output_directory(MPI_Comm comm, const Scenario& sc, const DirectoryClaim& claim,
                            const Provenance& prov, RunLock& lock) {
  std::string error, output_error;
  const std::string& dir = sc.output.directory;
  if (rank_of(comm) == 0) {
    error = lock.acquire(dir, claim.run_id);
    if (error.empty()) error = ownership_error(sc, claim);
    if (error.empty() && claim.overwrite) error = remove_run_files(sc);
    if (error.empty()) {
      try {  // the directory passed every check: a failure here is a full disk, say
        write_text_atomically(dir + "/scenario.resolved.yaml",
                              resolved_text(sc, claim.run_id, prov), "resolved scenario");
      } catch (const OutputError& e) {
        output_error = e.what();
      }
    }
    if (!error.empty() || !output_error.empty()) lock.release();
  }
  error = broadcast_error(comm, std::move(error));
  if (!error.empty()) throw InputError(error);
  output_error = broadcast_error(comm, std::move(output_error));
  if (!output_error.empty()) throw OutputError(output_error);
}

/// "N steps per row" of an output: the scenario's value, or about `rows_per_run` rows over the run.
std::int64_t cadence(int every, std::int64_t n_steps, std::int64_t rows_per_run) {
  return every > 0 ? every : std::max<std::int64_t>(1, n_steps / rows_per_run);
}

/// Set-up time and memory of a run, reduced over ranks: what issue 12 (scale out) follows.
struct ResourceUse {
  double setup_seconds;  ///< construction of the Simulation (wall s), slowest rank
  double rss_mb_min, rss_mb_mean, rss_mb_max;  ///< peak resident set size per rank (MiB)
};

/// This process's peak resident set size so far, in MiB (getrusage: KiB on Linux, bytes on
/// macOS); 0 if unknown.
double peak_rss_mb() {
  struct rusage usage {};
  if (getrusage(RUSAGE_SELF, &usage) != 0) return 0;
#ifdef __APPLE__
  return static_cast<double>(usage.ru_maxrss) / (1024.0 * 1024.0);
#else
  return static_cast<double>(usage.ru_maxrss) / 1024.0;
#endif
}

/// Collective: every rank holds the reduced set-up time and peak memory.
ResourceUse resource_use(MPI_Comm comm, double setup_seconds) {
  const double rss = peak_rss_mb();
  return {global_max(comm, setup_seconds), global_min(comm, rss),
          global_sum(comm, rss) / size_of(comm), global_max(comm, rss)};
}

/// One run of a scenario: the simulation, its writers and the time loop's bookkeeping. The
/// phases (start, time loop, end) are the methods; every rank holds one and calls them in the
/// same order, since most of them are collective.
// The step's phases (PhaseTimes, which never nest), the converged scheme's solve, then output.
constexpr int kPhases = 9;
const char* const kPhaseNames[kPhases] = {"integrate", "halo",  "neighbor", "contact", "wall",
                                          "strain",    "loads", "solve",    "output"};

class ScenarioRun {
 public:
  ScenarioRun(MPI_Comm comm, const Scenario& sc, const RunOptions& options,
              const DirectoryClaim& claim, int rank, int size)
      : comm_(comm),
        sc_(sc),
        restart_(options.restart),
        quiet_(options.quiet),
        rank_(rank),
        size_(size),
        talk_(rank == 0 && !options.quiet),
        prov_(options.provenance ? *options.provenance : make_provenance(comm, {}, {})),
        dir_(sc.output.directory),
        run_id_(claim.run_id),
        t0_(MPI_Wtime()),
        sim_(restart_ ? Simulation(comm, sc, *restart_) : Simulation(comm, sc)),
        setup_seconds_(MPI_Wtime() - t0_),
        n_steps_(step_count(sc, sim_.dt())),
        snap_every_(cadence(sc.output.snapshot_every, n_steps_, 20)),
        series_every_(cadence(sc.output.series_every, n_steps_, 1000)),
        first_step_(restart_ ? restart_->step + 1 : 1),
        t_ramp_(ramp_end(sc)),
        ck_path_(checkpoint_path(sc)) {
    // Collective: every rank calls it. After a restart the per-contact results are those of the
    // next step's force pass, so the checkpoint's step is not recorded again.
    d0_ = restart_ ? Diagnostics{} : sim_.diagnostics();
    last_ = d0_;
    if (restart_) result_.max_energy_ratio_second_half_load = restart_->max_energy_ratio;
    if (restart_ && n_steps_ <= restart_->step) {
      std::ostringstream msg;
      msg << sc.where("time.end")
          << ": key 'time.end': expected a time after the checkpoint's t = " << restart_->time
          << " s (step " << restart_->step << "), got " << sc.time.end
          << " s: nothing is left to run (the run's files are unchanged)";
      throw InputError(msg.str());
    }
    prov_.scheme = scheme_description(sim_.scheme_choice());
    // Every check has passed: only now is anything written.
    claim_output_directory(comm, sc, claim, prov_, lock_);
  }

  void print_start() const;
  void open_outputs();
  void time_loop();
  /// Exit code 3 (unstable) or 4 (stopped by a signal) with their messages; 0 otherwise.
  int report_interruption() const;
  void write_summary();
  /// Collective: the end time into the provenance; rank 0 rewrites the resolved scenario.
  void finish_provenance();

  RunResult& result() { return result_; }
  const Diagnostics& last() const { return last_; }

 private:
  void print_restart_start() const;
  void flush_breaks(bool new_frame);
  void write_snapshot();
  void record(const Diagnostics& d);
  bool write_checkpoint_now();
  void print_progress(std::int64_t s, double& last_progress) const;
  std::string summary_text(const double (&maxt)[kPhases], std::int64_t steps_run,
                           double loop_seconds, const ResourceUse& use) const;
  std::string timings_text(const double (&maxt)[kPhases], std::int64_t steps_run,
                           double loop_seconds, const ResourceUse& use) const;

  /// Times `write` into the output phase of this rank.
  template <class F>
  void timed_output(F&& write) {
    const double t = MPI_Wtime();
    write();
    output_seconds_ += MPI_Wtime() - t;
  }

  MPI_Comm comm_;
  const Scenario& sc_;
  const CheckpointData* restart_;
  bool quiet_;
  int rank_, size_;
  bool talk_;        ///< rank 0 prints progress and the summary
  Provenance prov_;  ///< written into every output file
  std::string dir_;
  std::string run_id_;
  RunLock lock_;  ///< rank 0: the lock on dir_, released when the run object goes
  double t0_;
  Simulation sim_;
  double setup_seconds_;
  std::int64_t n_steps_, snap_every_, series_every_, first_step_;
  double t_ramp_;  ///< end of the load ramp (0: no ramp, no energy-ratio check)
  std::string ck_path_;
  Diagnostics d0_, last_;
  RunResult result_;
  std::unique_ptr<SnapshotWriter> snapshots_;
  std::unique_ptr<TimeSeriesWriter> series_;
  std::unique_ptr<BrokenBondWriter> breaks_;  ///< bond failure log, if bonds are enabled
  std::unique_ptr<UniaxialRecorder> macro_;   ///< scenario `macro` measurements, if set
  double output_seconds_ = 0;  ///< series rows, snapshots and checkpoints in the loop, this rank
  double loop_start_ = 0;
  std::int64_t checkpoints_ = 0;
  int stopped_by_ = 0;  ///< the signal that stopped the run (0: none)
};

void ScenarioRun::print_restart_start() const {
  std::printf(
      "  restarted from step %lld (t = %.6g s) written on %lld rank%s, now on %d rank%s; "
      "%lld particles, %lld bonds broken so far\n",
      static_cast<long long>(restart_->step), restart_->time,
      static_cast<long long>(restart_->ranks), restart_->ranks == 1 ? "" : "s", size_,
      size_ > 1 ? "s" : "", static_cast<long long>(sim_.global_particle_count()),
      static_cast<long long>(restart_->bonds_broken));
  if (size_ > 1) print_partition(sim_.partition_history().front(), true);
  std::printf("  dt %.4g s, steps %lld..%lld to t = %g s; setup %.2f s\n", sim_.dt(),
              static_cast<long long>(restart_->step + 1), static_cast<long long>(n_steps_),
              sc_.time.end, setup_seconds_);
}

/// The header of the run: what is simulated, on how many ranks, with which time step.
void ScenarioRun::print_start() const {
  if (talk_) {
    std::printf("ddem: %s\n", sc_.title.empty() ? sc_.file.c_str() : sc_.title.c_str());
    if (restart_) {
      print_restart_start();
    } else {
      std::printf("  particles %lld on %d rank%s, bonds %lld, %s particles, scheme %s\n",
                  static_cast<long long>(sim_.global_particle_count()), size_, size_ > 1 ? "s" : "",
                  static_cast<long long>(d0_.bonds_intact),
                  sc_.material.deformable ? "deformable (DDEM)" : "rigid (standard DEM)",
                  prov_.scheme.c_str());
      if (size_ > 1) print_partition(sim_.partition_history().front(), true);
      if (sim_.neighbor_skin_raised())
        std::printf(
            "  neighbour skin %.4g m (neighbor.skin %g of the smallest radius: %.4g m) "
            "to reach every pair within bond.gap_tolerance %g\n",
            sim_.neighbor_skin(), sc_.neighbor.skin, sc_.neighbor.skin * sim_.min_radius(),
            sc_.material.bond.gap_tolerance);
      std::printf("  dt %.4g s (critical estimate %.4g s), %lld steps to t = %g s; setup %.2f s\n",
                  sim_.dt(), sim_.critical_dt(), static_cast<long long>(n_steps_), sc_.time.end,
                  setup_seconds_);
    }
    std::fflush(stdout);
  }
  if (sc_.time.dt > sim_.critical_dt() && talk_) {
    std::printf("  warning: dt is above the critical estimate (time.force_dt is set)\n");
  }
}

/// The writers (every rank holds them; only rank 0 touches the CSV files), continued after a
/// restart; a fresh run also writes its t = 0 output, which is not part of the time loop.
void ScenarioRun::open_outputs() {
  snapshots_ = std::make_unique<SnapshotWriter>(comm_, dir_, &prov_);
  series_ = restart_ ? std::make_unique<TimeSeriesWriter>(
                           comm_, dir_ + "/series.csv", series_columns(sc_),
                           TimeSeriesWriter::Continue{"step", static_cast<double>(restart_->step)})
                     : std::make_unique<TimeSeriesWriter>(comm_, dir_ + "/series.csv",
                                                          series_columns(sc_));
  if (restart_) snapshots_->resume(restart_->step);
  if (sc_.material.bond.enabled) {
    breaks_ = std::make_unique<BrokenBondWriter>(comm_, dir_, &prov_);
    if (restart_) breaks_->resume(restart_->step);
  }
  // Uniaxial compression measurements, at the series cadence by default.
  if (sc_.macro) {
    MacroSpec spec = *sc_.macro;
    if (spec.every <= 0) spec.every = static_cast<int>(series_every_);
    macro_ = std::make_unique<UniaxialRecorder>(comm_, sim_, spec, dir_,
                                                restart_ ? restart_->step : -1, d0_);
    if (!restart_) macro_->record(sim_, d0_);
  }
  if (!restart_) {
    record(d0_);
    write_snapshot();
  }
}

// The bond failure log is flushed with every snapshot and checkpoint; a checkpoint flushes it
// without adding a frame (frames follow the snapshots).
void ScenarioRun::flush_breaks(bool new_frame) {
  if (!breaks_) return;
  breaks_->add(sim_.take_bond_breaks());
  breaks_->write(sim_.time(), sim_.step_count(), new_frame);
}

void ScenarioRun::write_snapshot() {
  snapshots_->write(sim_.particles(), sim_.time(), sim_.step_count());
  flush_breaks(true);
}

/// A time-series row, and the paper's quasi-static check: the largest kinetic/elastic energy
/// ratio over the second half of the load ramp.
void ScenarioRun::record(const Diagnostics& d) {
  series_->row(series_row(d, MPI_Wtime() - t0_));
  if (t_ramp_ > 0 && d.time >= 0.5 * t_ramp_ && d.time <= t_ramp_ && d.elastic > 0)
    result_.max_energy_ratio_second_half_load =
        std::max(result_.max_energy_ratio_second_half_load, d.kinetic / d.elastic);
}

/// False if the state failed the stability test (then nothing is written and the run stops).
bool ScenarioRun::write_checkpoint_now() {
  if (!sim_.healthy()) return false;
  timed_output([&] {
    flush_breaks(false);
    CheckpointData data = sim_.checkpoint_state();
    data.max_energy_ratio = result_.max_energy_ratio_second_half_load;
    data.run_id = run_id_;
    write_checkpoint(comm_, ck_path_, data, &prov_);
  });
  ++checkpoints_;
  return true;
}

void ScenarioRun::print_progress(std::int64_t s, double& last_progress) const {
  const double now = MPI_Wtime();
  if (now - last_progress < sc_.output.progress_interval && s != n_steps_) return;
  const double rate = (s - first_step_ + 1) / (now - loop_start_);
  std::printf("  step %lld/%lld  t = %.4e s  %.0f steps/s  ETA %s\n", static_cast<long long>(s),
              static_cast<long long>(n_steps_), sim_.time(), rate,
              format_duration((n_steps_ - s) / rate).c_str());
  std::fflush(stdout);
  last_progress = now;
}

/// The steps, with their outputs at their cadences. Checkpoints: every N steps, every T seconds
/// of wall time (rank 0's clock, made collective through the step's reduction), on
/// SIGTERM/SIGUSR1, and at the end. Stops early on instability or a stop signal.
void ScenarioRun::time_loop() {
  const CheckpointSpec& cks = sc_.checkpoint;
  const bool checkpointing = cks.every > 0 || cks.interval > 0;
  loop_start_ = MPI_Wtime();
  double last_progress = loop_start_, last_checkpoint = loop_start_;
  sim_.tally_on_request();  // the pair sums of the diagnostics only on the steps that output
  for (std::int64_t s = first_step_; s <= n_steps_; ++s) {
    const std::size_t partitions = sim_.partition_history().size();
    if (g_stop_signal != 0) sim_.post_request(Simulation::request_stop);
    if (rank_ == 0 && cks.interval > 0 && MPI_Wtime() - last_checkpoint >= cks.interval)
      sim_.post_request(Simulation::request_checkpoint);
    const bool last_step = s == n_steps_;
    const bool series_due = s % series_every_ == 0 || last_step;
    const bool macro_due = macro_ && (s % macro_->every() == 0 || last_step);
    const bool snapshot_due = s % snap_every_ == 0 || last_step;
    const bool checkpoint_due =
        (cks.every > 0 && s % cks.every == 0) || (last_step && checkpointing && cks.at_end);
    // The steps whose outputs read the pair tally or the particles' stress and contact count
    // (a checkpoint decided during the step, by a signal or the interval, the step forms itself).
    if (series_due || macro_due || snapshot_due || checkpoint_due) sim_.request_tally();
    sim_.step();
    if (sim_.unstable()) break;
    if (talk_ && sim_.partition_history().size() > partitions) {
      print_partition(sim_.partition_history().back(), false);
      std::fflush(stdout);
    }
    if (series_due || macro_due)
      timed_output([&] {
        last_ = sim_.diagnostics();
        if (series_due) record(last_);
        if (macro_due) macro_->record(sim_, last_);
      });
    if (snapshot_due) timed_output([&] { write_snapshot(); });
    const bool stop = (sim_.requests() & Simulation::request_stop) != 0;
    if (stop || checkpoint_due || (sim_.requests() & Simulation::request_checkpoint)) {
      if (!write_checkpoint_now()) break;
      last_checkpoint = MPI_Wtime();
    }
    if (stop && !last_step) {
      // Which signal: rank 0's, shared so that every rank reports the same.
      int signo = g_stop_signal;
      MPI_Bcast(&signo, 1, MPI_INT, 0, comm_);
      stopped_by_ = signo != 0 ? signo : SIGTERM;
      break;
    }
    if (talk_ && sc_.output.progress) print_progress(s, last_progress);
  }
  result_.wall_seconds = MPI_Wtime() - t0_;
  result_.steps = sim_.step_count();
  result_.final_state = last_;
}

int ScenarioRun::report_interruption() const {
  if (sim_.unstable()) {
    if (rank_ == 0) {
      std::fprintf(stderr, "ddem: error: %s\n", sim_.instability_message().c_str());
      std::fprintf(stderr, "ddem: output up to step %lld kept in %s%s\n",
                   static_cast<long long>(last_.step), dir_.c_str(),
                   checkpoints_ > 0 || restart_ ? "; the last checkpoint is of a good state" : "");
      // The message's `ddem stability FILE` is the file without this run's --set overrides.
      std::fprintf(stderr,
                   "ddem: this run's scenario with its overrides: %s/scenario.resolved.yaml "
                   "(ddem stability reads it)\n",
                   dir_.c_str());
    }
    return 3;
  }
  if (stopped_by_ != 0) {
    if (rank_ == 0)
      std::fprintf(stderr,
                   "ddem: stopped by %s at step %lld (t = %.6g s); checkpoint written to %s\n"
                   "ddem: continue with: ddem run --restart %s\n",
                   signal_name(stopped_by_), static_cast<long long>(sim_.step_count()), sim_.time(),
                   ck_path_.c_str(), ck_path_.c_str());
    return 4;
  }
  return 0;
}

/// summary.txt's lines on the converged scheme's strain solves of the steps run (the same on
/// every rank): per step and in all, and the tolerance they used.
std::string strain_solve_summary(const Simulation& sim, const Scenario& sc,
                                 std::int64_t steps_run) {
  char line[256];
  const double n = static_cast<double>(std::max<std::int64_t>(steps_run, 1));
  std::snprintf(line, sizeof line,
                "  strain solves: %.2f residual evaluations, %.2f linear iterations, %.2f "
                "nonlinear iterations per step (%lld, %lld, %lld in all); %lld commits from "
                "the guess\n",
                static_cast<double>(sim.solver_function_evals_total()) / n,
                static_cast<double>(sim.solver_linear_iterations_total()) / n,
                static_cast<double>(sim.solver_iterations_total()) / n,
                static_cast<long long>(sim.solver_function_evals_total()),
                static_cast<long long>(sim.solver_linear_iterations_total()),
                static_cast<long long>(sim.solver_iterations_total()),
                static_cast<long long>(sim.commits_from_guess()));
  std::string out = line;
  const double tol = sim.solver_tolerance();
  std::snprintf(line, sizeof line, "  strain solve tolerance: %.3g of ||F(eps_prev)|| (%s)\n", tol,
                tol == sc.converged_tolerance ? "converged.tolerance" : "-ddem_snes_rtol");
  return out + line;
}

/// summary.txt: the final state beside the reference values, bonds, timing per phase.
std::string ScenarioRun::summary_text(const double (&maxt)[kPhases], std::int64_t steps_run,
                                      double loop_seconds, const ResourceUse& use) const {
  std::ostringstream out;
  const Diagnostics& d = last_;
  out << "final state at t = " << d.time << " s (step " << d.step << ")\n";
  out << "  run id " << run_id_ << "\n";
  out << "  scheme " << prov_.scheme << "\n";
  char line[256];
  const std::string not_at = reference_elsewhere(sc_.reference, d.time, sim_.dt());
  auto compare = [&](const char* name, double computed, const std::optional<double>& ref) {
    if (ref && !not_at.empty()) {
      std::snprintf(line, sizeof line, "  %-28s computed %.6e   %s\n", name, computed,
                    not_at.c_str());
    } else if (ref && *ref == 0.0) {
      std::snprintf(line, sizeof line, "  %-28s computed %.6e   reference 0   abs error %.3e\n",
                    name, computed, std::abs(computed));
    } else if (ref) {
      std::snprintf(line, sizeof line, "  %-28s computed %.6e   reference %.6e   error %+.3f%%\n",
                    name, computed, *ref, 100.0 * (computed - *ref) / std::abs(*ref));
    } else {
      std::snprintf(line, sizeof line, "  %-28s computed %.6e\n", name, computed);
    }
    out << line;
  };
  if (!sc_.monitor.top_set.empty())
    compare("shortening Delta H (m)", d.shortening, sc_.reference.shortening);
  if (sc_.monitor.probe_gid || sc_.monitor.probe_position)
    compare("probe lateral u_x (m)", d.probe_u.x, sc_.reference.probe_ux);
  if (!sc_.reference.source.empty()) out << "  reference: " << sc_.reference.source << "\n";
  std::snprintf(line, sizeof line,
                "  max kinetic/elastic energy ratio over the second half of the loading: %.4f\n",
                result_.max_energy_ratio_second_half_load);
  if (t_ramp_ > 0) out << line;
  if (macro_) out << uniaxial_summary(*macro_);
  std::snprintf(line, sizeof line, "  bonds intact %lld, broken %lld, active contacts %lld\n",
                static_cast<long long>(d.bonds_intact), static_cast<long long>(d.bonds_broken),
                static_cast<long long>(d.contacts_active));
  out << line;
  const double per = loop_seconds / (static_cast<double>(std::max<std::int64_t>(steps_run, 1)) *
                                     sim_.global_particle_count());
  std::snprintf(line, sizeof line,
                "  wall time %.2f s, %lld steps%s, %.3f us per particle-step (all ranks), %lld "
                "neighbor rebuilds\n",
                result_.wall_seconds, static_cast<long long>(steps_run),
                restart_ ? " since the restart" : "", per * 1e6 * size_,
                static_cast<long long>(sim_.rebuild_count()));
  if (checkpoints_ > 0)
    out << "  checkpoints written: " << checkpoints_ << " (" << ck_path_ << ")\n";
  out << line;
  if (sim_.scheme_choice().scheme == Scheme::converged)
    out << strain_solve_summary(sim_, sc_, steps_run);
  out << "  phase times (max over ranks, s):";
  for (int k = 0; k < kPhases; ++k) {
    std::snprintf(line, sizeof line, " %s %.3f", kPhaseNames[k], maxt[k]);
    out << line;
  }
  out << "\n";
  std::snprintf(line, sizeof line,
                "  set-up %.2f s; peak RSS per rank: min %.1f MB, mean %.1f MB, max %.1f MB\n",
                use.setup_seconds, use.rss_mb_min, use.rss_mb_mean, use.rss_mb_max);
  out << line;
  return out.str();
}

/// Machine-readable timing for scaling studies (scripts/strong_scaling.py, weak_scaling.py):
/// the phase columns, then set-up seconds and peak RSS per rank (MiB; min, mean, max).
std::string ScenarioRun::timings_text(const double (&maxt)[kPhases], std::int64_t steps_run,
                                      double loop_seconds, const ResourceUse& use) const {
  std::ostringstream timing;
  timing << "ranks,particles,steps,loop_seconds";
  for (int k = 0; k < kPhases; ++k) timing << "," << kPhaseNames[k];
  timing << ",setup_seconds,peak_rss_mb_min,peak_rss_mb_mean,peak_rss_mb_max";
  timing << "\n"
         << size_ << "," << sim_.global_particle_count() << "," << steps_run << "," << loop_seconds;
  for (int k = 0; k < kPhases; ++k) timing << "," << maxt[k];
  timing << "," << use.setup_seconds << "," << use.rss_mb_min << "," << use.rss_mb_mean << ","
         << use.rss_mb_max;
  timing << "\n";
  return timing.str();
}

/// Phase times, maximum over ranks (the slowest rank sets the pace; collective), set-up time and
/// peak memory per rank, then on rank 0 summary.txt, timings.csv and, unless quiet, the summary
/// on the terminal.
void ScenarioRun::write_summary() {
  const PhaseTimes& pt = sim_.times();
  double local[kPhases] = {pt.integrate, pt.halo,  pt.neighbor, pt.contact,     pt.wall,
                           pt.strain,    pt.loads, pt.solve,    output_seconds_};
  double maxt[kPhases];
  MPI_Reduce(local, maxt, kPhases, MPI_DOUBLE, MPI_MAX, 0, comm_);
  const double loop_seconds = MPI_Wtime() - loop_start_;
  const std::int64_t steps_run = sim_.step_count() - (first_step_ - 1);  // by this process
  const ResourceUse use = resource_use(comm_, setup_seconds_);
  const std::string summary =
      rank_ == 0 ? summary_text(maxt, steps_run, loop_seconds, use) : std::string();
  write_text_on_rank0(comm_, dir_ + "/summary.txt", summary + provenance_text(prov_), "summary");
  write_text_on_rank0(comm_, dir_ + "/timings.csv",
                      rank_ == 0 ? timings_text(maxt, steps_run, loop_seconds, use) : "",
                      "timings");
  if (rank_ != 0) return;
  if (!quiet_) {
    std::fputs(summary.c_str(), stdout);
    std::printf("  output: %s/{series.csv, particles.xdmf, snapshots/, summary.txt%s}\n",
                dir_.c_str(), breaks_ ? ", broken_bonds.h5, broken_bonds.xdmf" : "");
    std::fflush(stdout);
  }
}

void ScenarioRun::finish_provenance() {
  std::vector<char> now;
  if (rank_ == 0) {
    const std::string t = utc_now();
    now.assign(t.begin(), t.end());
  }
  broadcast_from_root(comm_, now);
  prov_.end_time.assign(now.begin(), now.end());
  write_text_on_rank0(comm_, dir_ + "/scenario.resolved.yaml", resolved_text(sc_, run_id_, prov_),
                      "resolved scenario");
}

}  // namespace

RunResult run_scenario(MPI_Comm comm, const Scenario& sc, const RunOptions& options) {
  StopSignals signals(options.handle_signals);
  int rank = 0, size = 1;
  MPI_Comm_rank(comm, &rank);
  MPI_Comm_size(comm, &size);
  DirectoryClaim claim;
  claim.restart = options.restart != nullptr;
  claim.checkpoint = options.restart_file.empty() ? checkpoint_path(sc) : options.restart_file;
  claim.overwrite = options.overwrite && !claim.restart;
  claim.run_id = agreed_run_id(comm, options);
  check_output_directory(comm, sc, claim);  // at once: before the specimen is built
  ScenarioRun run(comm, sc, options, claim, rank, size);
  run.print_start();
  run.open_outputs();
  run.time_loop();
  RunResult& result = run.result();
  result.exit_code = run.report_interruption();
  run.finish_provenance();
  if (result.exit_code == 0) run.write_summary();
  return result;
}

}  // namespace ddem
