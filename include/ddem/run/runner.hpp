#pragma once
// A whole run of a scenario: output directory, time loop, time series, snapshots, progress,
// the final comparison with reference values and the per-phase timing table.
#include <mpi.h>

#include "ddem/io/checkpoint.hpp"
#include "ddem/io/provenance.hpp"
#include "ddem/io/scenario.hpp"
#include "ddem/solver/simulation.hpp"

namespace ddem {

struct RunResult {
  int exit_code = 0;        ///< 0 finished, 3 unstable, 4 stopped by a signal (checkpoint written)
  Diagnostics final_state;  ///< diagnostics at the last good step
  double max_energy_ratio_second_half_load = 0;  ///< max KE/elastic for t in [t_ramp/2, t_ramp]
  double wall_seconds = 0;
  std::int64_t steps = 0;
};

struct RunOptions {
  bool quiet = false;  ///< no progress or summary on the terminal
  /// Continue this checkpoint (read on every rank) instead of starting at t = 0. The scenario
  /// must be the checkpoint's (run-control keys may differ).
  const CheckpointData* restart = nullptr;
  std::string restart_file;  ///< the file `restart` was read from (for messages)
  /// SIGTERM and SIGUSR1 (what batch schedulers send before the wall-time limit) make the run
  /// write a checkpoint and stop with exit code 4. Off for embedding in other programs.
  bool handle_signals = true;
  /// How the run was started (make_provenance), written into every output; null: the runner
  /// makes one without a command line (a program that embeds the library).
  const Provenance* provenance = nullptr;
  /// A fresh run into a directory holding another run's files removes those files first
  /// (only the files ddem writes); without it such a run is refused (InputError).
  bool overwrite = false;
};

/// Runs the scenario to time.end. Collective. Rank 0 prints unless `quiet`.
/// Writes into scenario.output.directory: scenario.resolved.yaml, series.csv, particles.xdmf,
/// snapshots/*.h5, summary.txt, timings.csv and, if enabled, the checkpoint; each carries the
/// provenance (the resolved scenario's is rewritten with the end time when the run ends).
/// Everything that can be checked before the first byte is written is checked first (the scenario's
/// specimen, sets, probe, overlaps and time step, the step count, the output paths, the directory's
/// lock and owner, a restart's run id and time left): a refused run throws InputError on every rank
/// and leaves no file behind (run_directory.hpp). The directory is locked while the run goes.
RunResult run_scenario(MPI_Comm comm, const Scenario& scenario, const RunOptions& options);
inline RunResult run_scenario(MPI_Comm comm, const Scenario& scenario, bool quiet) {
  RunOptions o;
  o.quiet = quiet;
  o.handle_signals = false;
  return run_scenario(comm, scenario, o);
}

/// Installs the SIGTERM/SIGUSR1 handlers of run_scenario now (the ddem program: first thing in
/// main, before MPI_Init). A signal that arrives before the time loop is then remembered, and the
/// run stops after its first step with a checkpoint (exit status 4), instead of killing the
/// process; a run refused by its checks still exits 2.
void install_stop_handlers_early();

/// The checkpoint file of a scenario: checkpoint.file, relative to output.directory.
std::string checkpoint_path(const Scenario& scenario);

}  // namespace ddem
