#pragma once
// A whole run of a scenario: output directory, time loop, time series, snapshots, progress,
// the final comparison with reference values and the per-phase timing table.
#include <mpi.h>

#include "ddem/scenario.hpp"
#include "ddem/simulation.hpp"

namespace ddem {

struct RunResult {
  int exit_code = 0;                             ///< 0 finished, 3 unstable
  Diagnostics final_state;                       ///< diagnostics at the last good step
  double max_energy_ratio_second_half_load = 0;  ///< max KE/elastic for t in [t_ramp/2, t_ramp]
  double wall_seconds = 0;
  std::int64_t steps = 0;
};

/// Runs the scenario to time.end. Collective. Rank 0 prints unless `quiet`.
/// Writes into scenario.output.directory: scenario.resolved.yaml, series.csv, particles.xdmf,
/// snapshots/*.h5 and summary.txt.
RunResult run_scenario(MPI_Comm comm, const Scenario& scenario, bool quiet);

}  // namespace ddem
