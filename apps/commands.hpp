#pragma once
// The subcommands of the ddem program; ddem.cpp dispatches to them. Each returns the exit code:
// 0 done, 1 failure, 2 bad input (arguments, scenario or files), 3 unstable run, 4 stopped.
#include "cli_common.hpp"

namespace ddem::cli {

/// The text `ddem COMMAND --help` (or -h, or `ddem help COMMAND`) prints: the command's usage
/// and options. Each is defined in its command's file.
extern const char* const kRunHelp;        // cmd_run.cpp
extern const char* const kStabilityHelp;  // cmd_stability.cpp
extern const char* const kGenerateHelp;   // cmd_generate.cpp
extern const char* const kStatsHelp;      // cmd_generate.cpp
extern const char* const kAnalyzeHelp;    // cmd_analyze.cpp
extern const char* const kPartitionHelp;  // cmd_partition.cpp
extern const char* const kCheckHelp;      // cmd_check.cpp
extern const char* const kSchemaHelp;     // cmd_check.cpp

/// `ddem run SCENARIO.yaml` and `ddem run --restart CHECKPOINT.h5` (cmd_run.cpp).
int run_command(const Args& args, int rank, bool& check_leaks);

/// `ddem stability`: the lagged scheme's iteration matrix at t = 0 (cmd_stability.cpp).
int stability_command(const Args& args, int rank, bool& check_leaks);

/// `ddem generate` / `ddem stats` (argv[1]), serial on rank 0 (cmd_generate.cpp). Collective;
/// finalises MPI.
int specimen_command(int argc, char** argv, int rank);

/// `ddem analyze RUN_DIR [--range LO HI] [--strain bagi|plate] [--json FILE]`: elastic constants
/// of a uniaxial compression run (paper Section 5.2) beside Voigt's estimates (Eq. 44-48, 59).
/// With --json FILE every printed value is also written to FILE as one flat JSON object (full
/// precision; null for the E_p, nu_p, k_n/(E_p rho) of rigid runs). Runs on the calling process
/// only (no MPI); argv[1] is "analyze". 0 done, 2 bad arguments, not a run directory, no macro
/// data or too few samples in range (cmd_analyze.cpp).
int analyze_command(int argc, char** argv);

/// `ddem partition SCENARIO.yaml --ranks P`: the partition a P-rank run would make, planned on
/// the ranks at hand (cmd_partition.cpp). Collective; finalises MPI.
int partition_command(int argc, char** argv, int rank);

/// `ddem check SCENARIO.yaml [--set ...] [--ranks P] [--cost US]`: validates the scenario and
/// prints the resolved scenario, the particle count, time step, step count and estimates of
/// the memory per rank and the wall time, without running (cmd_check.cpp). Collective;
/// finalises MPI.
int check_command(int argc, char** argv, int rank);

/// `ddem schema`: the JSON Schema of the scenario format (docs/scenario.schema.json), from the
/// validator's key tables, on stdout (cmd_check.cpp). Rank 0 only; finalises MPI.
int schema_command(int argc, char** argv, int rank);

}  // namespace ddem::cli
