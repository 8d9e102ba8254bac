#include "ddem/runner.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "ddem/output.hpp"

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

void print_partition(const std::pair<std::int64_t, PartitionReport>& event) {
  const PartitionReport& pr = event.second;
  std::printf("  %s partition at step %lld: edge cut %lld, imbalance %.3f (max/mean work)\n",
              event.first == 0 ? "METIS" : "METIS re-", static_cast<long long>(event.first),
              static_cast<long long>(pr.edge_cut), pr.imbalance);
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

}  // namespace

RunResult run_scenario(MPI_Comm comm, const Scenario& sc, bool quiet) {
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
  Simulation sim(comm, sc);
  const double setup_seconds = MPI_Wtime() - t0;
  const std::int64_t n_steps = static_cast<std::int64_t>(std::ceil(sc.time.end / sim.dt() - 1e-9));
  const std::int64_t snap_every = sc.output.snapshot_every > 0
                                      ? sc.output.snapshot_every
                                      : std::max<std::int64_t>(1, n_steps / 20);
  const std::int64_t series_every = sc.output.series_every > 0
                                        ? sc.output.series_every
                                        : std::max<std::int64_t>(1, n_steps / 1000);

  const Diagnostics d0 = sim.diagnostics();  // collective: every rank calls it
  if (talk) {
    std::printf("ddem: %s\n", sc.title.empty() ? sc.file.c_str() : sc.title.c_str());
    std::printf("  particles %lld on %d rank%s, bonds %lld, %s particles, scheme %s\n",
                static_cast<long long>(sim.global_particle_count()), size, size > 1 ? "s" : "",
                static_cast<long long>(d0.bonds_intact),
                sc.material.deformable ? "deformable (DDEM)" : "rigid (standard DEM)",
                sc.scheme.c_str());
    if (size > 1) print_partition(sim.partition_history().front());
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
  TimeSeriesWriter series(comm, dir + "/series.csv", series_columns(sc));

  RunResult result;
  const double t_ramp = ramp_end(sc);
  auto record = [&](const Diagnostics& d) {
    series.row(series_row(d, MPI_Wtime() - t0));
    if (t_ramp > 0 && d.time >= 0.5 * t_ramp && d.time <= t_ramp && d.elastic > 0)
      result.max_energy_ratio_second_half_load =
          std::max(result.max_energy_ratio_second_half_load, d.kinetic / d.elastic);
  };
  double output_seconds = 0;  // series rows and snapshots inside the time loop, this rank
  auto timed_output = [&](auto&& write) {
    const double t = MPI_Wtime();
    write();
    output_seconds += MPI_Wtime() - t;
  };
  record(d0);  // the t = 0 output is not part of the time loop
  snapshots.write(sim.particles(), sim.time(), sim.step_count());

  const double loop_start = MPI_Wtime();
  double last_progress = loop_start;
  Diagnostics last = d0;
  for (std::int64_t s = 1; s <= n_steps; ++s) {
    const std::size_t partitions = sim.partition_history().size();
    sim.step();
    if (sim.unstable()) break;
    if (talk && sim.partition_history().size() > partitions) {
      print_partition(sim.partition_history().back());
      std::fflush(stdout);
    }
    const bool last_step = s == n_steps;
    if (s % series_every == 0 || last_step)
      timed_output([&] {
        last = sim.diagnostics();
        record(last);
      });
    if (s % snap_every == 0 || last_step)
      timed_output([&] { snapshots.write(sim.particles(), sim.time(), sim.step_count()); });
    if (talk && sc.output.progress) {
      const double now = MPI_Wtime();
      if (now - last_progress >= sc.output.progress_interval || last_step) {
        const double rate = s / (now - loop_start);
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
      std::fprintf(stderr, "ddem: output up to step %lld kept in %s\n",
                   static_cast<long long>(last.step), dir.c_str());
    }
    result.exit_code = 3;
    return result;
  }

  // Phase timing, maximum over ranks (the slowest rank sets the pace).
  const PhaseTimes& pt = sim.times();
  double local[9] = {pt.integrate, pt.halo,   pt.neighbor, pt.contact,    pt.wall,
                     pt.gather,    pt.strain, pt.loads,    output_seconds};
  double maxt[9];
  MPI_Reduce(local, maxt, 9, MPI_DOUBLE, MPI_MAX, 0, comm);
  const double loop_seconds = MPI_Wtime() - loop_start;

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
    std::snprintf(line, sizeof line, "  bonds intact %lld, broken %lld, active contacts %lld\n",
                  static_cast<long long>(d.bonds_intact), static_cast<long long>(d.bonds_broken),
                  static_cast<long long>(d.contacts_active));
    out << line;
    const double per =
        loop_seconds / (static_cast<double>(sim.step_count()) * sim.global_particle_count());
    std::snprintf(line, sizeof line,
                  "  wall time %.2f s, %lld steps, %.3f us per particle-step (all ranks), %lld "
                  "neighbour rebuilds\n",
                  result.wall_seconds, static_cast<long long>(sim.step_count()), per * 1e6 * size,
                  static_cast<long long>(sim.rebuild_count()));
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
           << size << "," << sim.global_particle_count() << "," << sim.step_count() << ","
           << loop_seconds;
    for (int k = 0; k < 9; ++k) timing << "," << maxt[k];
    timing << "\n";
    if (!quiet) {
      std::fputs(out.str().c_str(), stdout);
      std::printf("  output: %s/{series.csv, particles.xdmf, snapshots/, summary.txt}\n",
                  dir.c_str());
      std::fflush(stdout);
    }
  }
  return result;
}

}  // namespace ddem
