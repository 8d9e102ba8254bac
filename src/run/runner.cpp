#include "ddem/run/runner.hpp"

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
#include "ddem/run/uniaxial.hpp"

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
  if (s < 60)
    std::snprintf(buf, sizeof buf, "%.0fs", s);
  else if (s < 3600)
    std::snprintf(buf, sizeof buf, "%dm%02ds", int(s) / 60, int(s) % 60);
  else
    std::snprintf(buf, sizeof buf, "%dh%02dm", int(s) / 3600, (int(s) % 3600) / 60);
  return buf;
}

// The signal that asked the run to stop (0: none). Set by the handler, read by the time loop.
volatile std::sig_atomic_t g_stop_signal = 0;

extern "C" void remember_stop_signal(int signo) { g_stop_signal = signo; }

// Installs the stop handlers for one run and restores the previous ones afterwards.
class StopSignals {
 public:
  explicit StopSignals(bool enable) : enabled_(enable) {
    g_stop_signal = 0;
    if (!enabled_) return;
    struct sigaction sa {};
    sa.sa_handler = remember_stop_signal;
    sigemptyset(&sa.sa_mask);
    sigaction(SIGTERM, &sa, &old_term_);
    sigaction(SIGUSR1, &sa, &old_usr1_);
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

std::string checkpoint_path(const Scenario& sc) {
  const std::filesystem::path file(sc.checkpoint.file);
  return file.is_absolute() ? file.string()
                            : (std::filesystem::path(sc.output.directory) / file).string();
}

RunResult run_scenario(MPI_Comm comm, const Scenario& sc, const RunOptions& options) {
  const bool quiet = options.quiet;
  const CheckpointData* restart = options.restart;
  StopSignals signals(options.handle_signals);
  int rank = 0, size = 1;
  MPI_Comm_rank(comm, &rank);
  MPI_Comm_size(comm, &size);
  const bool talk = rank == 0 && !quiet;
  const std::string dir = sc.output.directory;
  if (rank == 0) {
    std::filesystem::create_directories(dir);
    std::ofstream(dir + "/scenario.resolved.yaml") << sc.resolved_yaml;
  }
  MPI_Barrier(comm);

  const double t0 = MPI_Wtime();
  Simulation sim = restart ? Simulation(comm, sc, *restart) : Simulation(comm, sc);
  const double setup_seconds = MPI_Wtime() - t0;
  const std::int64_t n_steps = static_cast<std::int64_t>(std::ceil(sc.time.end / sim.dt() - 1e-9));
  const std::int64_t snap_every = sc.output.snapshot_every > 0
                                      ? sc.output.snapshot_every
                                      : std::max<std::int64_t>(1, n_steps / 20);
  const std::int64_t series_every = sc.output.series_every > 0
                                        ? sc.output.series_every
                                        : std::max<std::int64_t>(1, n_steps / 1000);

  // Collective: every rank calls it. After a restart the per-contact results are those of the
  // next step's force pass, so the checkpoint's step is not recorded again.
  const Diagnostics d0 = restart ? Diagnostics{} : sim.diagnostics();
  if (talk && restart) {
    std::printf("ddem: %s\n", sc.title.empty() ? sc.file.c_str() : sc.title.c_str());
    std::printf(
        "  restarted from step %lld (t = %.6g s) written on %lld rank%s, now on %d rank%s; "
        "%lld particles, %lld bonds broken so far\n",
        static_cast<long long>(restart->step), restart->time,
        static_cast<long long>(restart->ranks), restart->ranks == 1 ? "" : "s", size,
        size > 1 ? "s" : "", static_cast<long long>(sim.global_particle_count()),
        static_cast<long long>(restart->bonds_broken));
    if (size > 1) print_partition(sim.partition_history().front(), true);
    std::printf("  dt %.4g s, steps %lld..%lld to t = %g s; setup %.2f s\n", sim.dt(),
                static_cast<long long>(restart->step + 1), static_cast<long long>(n_steps),
                sc.time.end, setup_seconds);
    std::fflush(stdout);
  }
  if (talk && !restart) {
    std::printf("ddem: %s\n", sc.title.empty() ? sc.file.c_str() : sc.title.c_str());
    std::printf("  particles %lld on %d rank%s, bonds %lld, %s particles, scheme %s\n",
                static_cast<long long>(sim.global_particle_count()), size, size > 1 ? "s" : "",
                static_cast<long long>(d0.bonds_intact),
                sc.material.deformable ? "deformable (DDEM)" : "rigid (standard DEM)",
                to_string(sc.scheme).c_str());
    if (size > 1) print_partition(sim.partition_history().front(), true);
    std::printf("  dt %.4g s (critical estimate %.4g s), %lld steps to t = %g s; setup %.2f s\n",
                sim.dt(), sim.critical_dt(), static_cast<long long>(n_steps), sc.time.end,
                setup_seconds);
    std::fflush(stdout);
  }
  if (sc.time.dt > sim.critical_dt() && talk) {
    std::printf("  warning: dt is above the critical estimate (time.force_dt is set)\n");
  }

  // Every rank holds the writers; only rank 0 touches the CSV file.
  SnapshotWriter snapshots(comm, dir);
  const std::int64_t first_step = restart ? restart->step + 1 : 1;
  std::unique_ptr<TimeSeriesWriter> series_ptr =
      restart ? std::make_unique<TimeSeriesWriter>(
                    comm, dir + "/series.csv", series_columns(sc),
                    TimeSeriesWriter::Continue{"step", static_cast<double>(restart->step)})
              : std::make_unique<TimeSeriesWriter>(comm, dir + "/series.csv", series_columns(sc));
  TimeSeriesWriter& series = *series_ptr;
  if (restart) snapshots.resume(restart->step);
  // The bond failure log, flushed with every snapshot and checkpoint.
  std::unique_ptr<BrokenBondWriter> breaks;
  if (sc.material.bond.enabled) {
    breaks = std::make_unique<BrokenBondWriter>(comm, dir);
    if (restart) breaks->resume(restart->step);
  }
  // A checkpoint flushes the log without adding a frame (frames follow the snapshots).
  auto flush_breaks = [&](bool new_frame) {
    if (!breaks) return;
    breaks->add(sim.take_bond_breaks());
    breaks->write(sim.time(), sim.step_count(), new_frame);
  };
  auto write_snapshot = [&]() {
    snapshots.write(sim.particles(), sim.time(), sim.step_count());
    flush_breaks(true);
  };

  RunResult result;
  if (restart) result.max_energy_ratio_second_half_load = restart->max_energy_ratio;
  const double t_ramp = ramp_end(sc);
  auto record = [&](const Diagnostics& d) {
    series.row(series_row(d, MPI_Wtime() - t0));
    if (t_ramp > 0 && d.time >= 0.5 * t_ramp && d.time <= t_ramp && d.elastic > 0)
      result.max_energy_ratio_second_half_load =
          std::max(result.max_energy_ratio_second_half_load, d.kinetic / d.elastic);
  };
  double output_seconds = 0;  // series rows, snapshots and checkpoints in the time loop, this rank
  auto timed_output = [&](auto&& write) {
    const double t = MPI_Wtime();
    write();
    output_seconds += MPI_Wtime() - t;
  };
  // Uniaxial compression measurements (scenario `macro`), at the series cadence by default.
  std::unique_ptr<UniaxialRecorder> macro;
  if (sc.macro) {
    MacroSpec spec = *sc.macro;
    if (spec.every <= 0) spec.every = static_cast<int>(series_every);
    macro =
        std::make_unique<UniaxialRecorder>(comm, sim, spec, dir, restart ? restart->step : -1, d0);
    if (!restart) macro->record(sim, d0);
  }
  if (!restart) {
    record(d0);  // the t = 0 output is not part of the time loop
    write_snapshot();
  }

  // Checkpoints: every N steps, every T seconds of wall time (rank 0's clock, made collective
  // through the step's reduction), on SIGTERM/SIGUSR1, and at the end.
  const CheckpointSpec& cks = sc.checkpoint;
  const std::string ck_path = checkpoint_path(sc);
  const bool checkpointing = cks.every > 0 || cks.interval > 0;
  std::int64_t checkpoints = 0;
  // False if the state failed the stability test (then nothing is written and the run stops).
  auto write_ck = [&]() {
    if (!sim.healthy()) return false;
    timed_output([&] {
      flush_breaks(false);
      CheckpointData data = sim.checkpoint_state();
      data.max_energy_ratio = result.max_energy_ratio_second_half_load;
      write_checkpoint(comm, ck_path, data);
    });
    ++checkpoints;
    return true;
  };

  const double loop_start = MPI_Wtime();
  double last_progress = loop_start, last_checkpoint = loop_start;
  Diagnostics last = d0;
  int stopped_by = 0;
  for (std::int64_t s = first_step; s <= n_steps; ++s) {
    const std::size_t partitions = sim.partition_history().size();
    if (g_stop_signal != 0) sim.post_request(Simulation::request_stop);
    if (rank == 0 && cks.interval > 0 && MPI_Wtime() - last_checkpoint >= cks.interval)
      sim.post_request(Simulation::request_checkpoint);
    sim.step();
    if (sim.unstable()) break;
    if (talk && sim.partition_history().size() > partitions) {
      print_partition(sim.partition_history().back(), false);
      std::fflush(stdout);
    }
    const bool last_step = s == n_steps;
    const bool series_due = s % series_every == 0 || last_step;
    const bool macro_due = macro && (s % macro->every() == 0 || last_step);
    if (series_due || macro_due)
      timed_output([&] {
        last = sim.diagnostics();
        if (series_due) record(last);
        if (macro_due) macro->record(sim, last);
      });
    if (s % snap_every == 0 || last_step) timed_output(write_snapshot);
    const bool stop = (sim.requests() & Simulation::request_stop) != 0;
    if (stop || (cks.every > 0 && s % cks.every == 0) ||
        (sim.requests() & Simulation::request_checkpoint) ||
        (last_step && checkpointing && cks.at_end)) {
      if (!write_ck()) break;
      last_checkpoint = MPI_Wtime();
    }
    if (stop && !last_step) {
      // Which signal: rank 0's, shared so that every rank reports the same.
      int signo = g_stop_signal;
      MPI_Bcast(&signo, 1, MPI_INT, 0, comm);
      stopped_by = signo != 0 ? signo : SIGTERM;
      break;
    }
    if (talk && sc.output.progress) {
      const double now = MPI_Wtime();
      if (now - last_progress >= sc.output.progress_interval || last_step) {
        const double rate = (s - first_step + 1) / (now - loop_start);
        std::printf("  step %lld/%lld  t = %.4e s  %.0f steps/s  ETA %s\n",
                    static_cast<long long>(s), static_cast<long long>(n_steps), sim.time(), rate,
                    format_duration((n_steps - s) / rate).c_str());
        std::fflush(stdout);
        last_progress = now;
      }
    }
  }
  result.wall_seconds = MPI_Wtime() - t0;
  result.steps = sim.step_count();
  result.final_state = last;

  if (sim.unstable()) {
    if (rank == 0) {
      std::fprintf(stderr, "ddem: error: %s\n", sim.instability_message().c_str());
      std::fprintf(stderr, "ddem: output up to step %lld kept in %s%s\n",
                   static_cast<long long>(last.step), dir.c_str(),
                   checkpoints > 0 || restart ? "; the last checkpoint is of a good state" : "");
    }
    result.exit_code = 3;
    return result;
  }
  if (stopped_by != 0) {
    if (rank == 0)
      std::fprintf(stderr,
                   "ddem: stopped by %s at step %lld (t = %.6g s); checkpoint written to %s\n"
                   "ddem: continue with: ddem run --restart %s\n",
                   signal_name(stopped_by), static_cast<long long>(sim.step_count()), sim.time(),
                   ck_path.c_str(), ck_path.c_str());
    result.exit_code = 4;
    return result;
  }

  // Phase timing, maximum over ranks (the slowest rank sets the pace).
  const PhaseTimes& pt = sim.times();
  double local[9] = {pt.integrate, pt.halo,   pt.neighbor, pt.contact,    pt.wall,
                     pt.gather,    pt.strain, pt.loads,    output_seconds};
  double maxt[9];
  MPI_Reduce(local, maxt, 9, MPI_DOUBLE, MPI_MAX, 0, comm);
  const double loop_seconds = MPI_Wtime() - loop_start;
  const std::int64_t steps_run = sim.step_count() - (first_step - 1);  // by this process

  if (rank == 0) {
    std::ostringstream out;
    const Diagnostics& d = last;
    out << "final state at t = " << d.time << " s (step " << d.step << ")\n";
    char line[256];
    auto compare = [&](const char* name, double computed, const std::optional<double>& ref) {
      if (ref && *ref == 0.0) {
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
    if (!sc.monitor.top_set.empty())
      compare("shortening Delta H (m)", d.shortening, sc.reference.shortening);
    if (sc.monitor.probe_gid || sc.monitor.probe_position)
      compare("probe lateral u_x (m)", d.probe_u.x, sc.reference.probe_ux);
    if (!sc.reference.source.empty()) out << "  reference: " << sc.reference.source << "\n";
    std::snprintf(line, sizeof line,
                  "  max kinetic/elastic energy ratio over the second half of the loading: %.4f\n",
                  result.max_energy_ratio_second_half_load);
    if (t_ramp > 0) out << line;
    if (macro) out << uniaxial_summary(*macro);
    std::snprintf(line, sizeof line, "  bonds intact %lld, broken %lld, active contacts %lld\n",
                  static_cast<long long>(d.bonds_intact), static_cast<long long>(d.bonds_broken),
                  static_cast<long long>(d.contacts_active));
    out << line;
    const double per = loop_seconds / (static_cast<double>(std::max<std::int64_t>(steps_run, 1)) *
                                       sim.global_particle_count());
    std::snprintf(line, sizeof line,
                  "  wall time %.2f s, %lld steps%s, %.3f us per particle-step (all ranks), %lld "
                  "neighbour rebuilds\n",
                  result.wall_seconds, static_cast<long long>(steps_run),
                  restart ? " since the restart" : "", per * 1e6 * size,
                  static_cast<long long>(sim.rebuild_count()));
    if (checkpoints > 0)
      out << "  checkpoints written: " << checkpoints << " (" << ck_path << ")\n";
    out << line;
    const char* names[9] = {"integrate", "halo",   "neighbour", "contact", "wall",
                            "gather",    "strain", "loads",     "output"};
    out << "  phase times (max over ranks, s):";
    for (int k = 0; k < 9; ++k) {
      std::snprintf(line, sizeof line, " %s %.3f", names[k], maxt[k]);
      out << line;
    }
    out << "\n";
    std::ofstream(dir + "/summary.txt") << out.str();
    // Machine-readable timing for scaling studies (scripts/strong_scaling.py).
    std::ofstream timing(dir + "/timings.csv");
    timing << "ranks,particles,steps,loop_seconds";
    for (int k = 0; k < 9; ++k) timing << "," << names[k];
    timing << "\n"
           << size << "," << sim.global_particle_count() << "," << steps_run << "," << loop_seconds;
    for (int k = 0; k < 9; ++k) timing << "," << maxt[k];
    timing << "\n";
    if (!quiet) {
      std::fputs(out.str().c_str(), stdout);
      std::printf("  output: %s/{series.csv, particles.xdmf, snapshots/, summary.txt%s}\n",
                  dir.c_str(), breaks ? ", broken_bonds.h5, broken_bonds.xdmf" : "");
      std::fflush(stdout);
    }
  }
  return result;
}

}  // namespace ddem
