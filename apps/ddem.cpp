// ddem command-line program: dispatch to the subcommands (commands.hpp).
//   ddem run SCENARIO.yaml [--set path.to.key=value ...] [--quiet] [-- PETSc options]
#include <mpi.h>
#include <petscversion.h>

#include <cstdio>
#include <cstring>
#include <string>

#include "commands.hpp"
#include "ddem/core/leak_check.hpp"
#include "ddem/io/output.hpp"
#include "ddem/run/runner.hpp"
#include "ddem/version.hpp"

namespace {

const char* kUsage =
    "usage: ddem run SCENARIO.yaml [--set path.to.key=value ...] [--overwrite] [--quiet]\n"
    "                [-- PETSc options]\n"
    "       ddem run --restart CHECKPOINT.h5 [--set ...] [--quiet] [-- PETSc options]\n"
    "       ddem stability SCENARIO.yaml [--set ...] [--csv PATH] [--iterations N]\n"
    "       ddem generate SCENARIO.yaml --out FILE.{csv,h5} [--set ...] [--gap-tolerance T]\n"
    "                     [--quiet]\n"
    "       ddem stats FILE.{csv,h5} [--gap-tolerance T]\n"
    "                  [--cylinder D H | --box X0 Y0 Z0 X1 Y1 Z1 | --bounding-cylinder]\n"
    "       ddem analyze RUN_DIR [--range LO HI] [--strain bagi|plate] [--json FILE]\n"
    "       ddem partition SCENARIO.yaml --ranks P [--set ...]\n"
    "       ddem check SCENARIO.yaml [--set ...] [--ranks P] [--cost US] [--quiet]\n"
    "       ddem schema\n"
    "       ddem COMMAND --help | ddem help COMMAND\n"
    "       ddem --help | --version\n"
    "\n"
    "  run        run the scenario to time.end, writing into output.directory\n"
    "  stability  estimate the spectral radius of the lagged scheme's iteration matrix at t = 0\n"
    "             (Eq. 38-41), the stable range of E_p and a relaxation factor\n"
    "  --restart  continue a checkpointed run, on any number of ranks; the scenario is the\n"
    "             checkpoint's, output goes beside the checkpoint; --set may change time.end,\n"
    "             output.*, checkpoint.*, partition.*, instability.*, title and the scheme\n"
    "  generate   build the scenario's specimen, print its statistics (Table 2) and write it\n"
    "  stats      statistics of a particle file; porosity in the given domain (m; cylinder\n"
    "             axis z, bottom centre at the origin), default the spheres' bounding box;\n"
    "             gap tolerance default 0.05 (contacts: gap <= T (rho_i + rho_j) / 2)\n"
    "  analyze    E and nu of a run with a `macro` section over the linear range (default plate\n"
    "             stress 10-50% of the peak; --range: axial strains, compression positive),\n"
    "             their dimensionless forms, Voigt's estimates and the peak stress; --json FILE\n"
    "             also writes every printed value to FILE (JSON, full precision)\n"
    "  partition  the partition a P-rank run would make (owned and ghost particles per rank,\n"
    "             pairs cut, balance, halo bytes per step), computed on the ranks at hand\n"
    "  check      validate the scenario and print the resolved scenario, particles, time step,\n"
    "             steps and estimates of memory per rank and wall time, without running\n"
    "  schema     the JSON Schema of the scenario format (docs/scenario.schema.json)\n"
    "  --set      override any scenario key (YAML value syntax), repeatable\n"
    "  --overwrite  run: remove an earlier run's files from output.directory (only ddem's)\n"
    "  --quiet    no progress or summary on the terminal\n"
    "  --         everything after goes to PETSc (used by the converged scheme)\n"
    "  --help     with a command: that command's usage and options\n"
    "  --version  version, git commit and dirty flag, compiler, build type and flags\n";

/// The help text `ddem COMMAND --help` (or -h, before any "--") and `ddem help COMMAND` ask for;
/// null when they do not.
const char* command_help(int argc, char** argv) {
  using namespace ddem::cli;
  static const struct {
    const char* name;
    const char* help;
  } kHelp[] = {{"run", kRunHelp},     {"stability", kStabilityHelp}, {"generate", kGenerateHelp},
               {"stats", kStatsHelp}, {"analyze", kAnalyzeHelp},     {"partition", kPartitionHelp},
               {"check", kCheckHelp}, {"schema", kSchemaHelp}};
  if (argc < 3) return nullptr;
  const bool help_command = std::strcmp(argv[1], "help") == 0;
  const char* command = help_command ? argv[2] : argv[1];
  const char* text = nullptr;
  for (const auto& h : kHelp)
    if (std::strcmp(command, h.name) == 0) text = h.help;
  if (text == nullptr || (help_command && argc == 3)) return text;
  for (int k = 2; k < argc && std::strcmp(argv[k], "--") != 0; ++k)
    if (std::strcmp(argv[k], "--help") == 0 || std::strcmp(argv[k], "-h") == 0) return text;
  return nullptr;
}

/// `ddem --version`: what this build is, for bug reports and run logs.
void print_version() {
  char mpi[MPI_MAX_LIBRARY_VERSION_STRING] = {};
  int length = 0;
  MPI_Get_library_version(mpi, &length);
  std::string mpi_line(mpi, static_cast<std::size_t>(length));
  mpi_line = mpi_line.substr(0, mpi_line.find_first_of("\n,"));
  std::printf("ddem %s (git %s)\n", DDEM_VERSION, DDEM_GIT_DESCRIBE);
  std::printf("  commit      %s (uncommitted changes: %s)\n", DDEM_GIT_COMMIT, DDEM_GIT_DIRTY);
  std::printf("  compiler    %s\n", DDEM_COMPILER);
  std::printf("  build type  %s\n", DDEM_BUILD_TYPE);
  std::printf("  flags       %s\n", DDEM_CXX_FLAGS);
  std::printf("  MPI         %s\n", mpi_line.c_str());
  std::printf("  PETSc       %d.%d.%d\n", PETSC_VERSION_MAJOR, PETSC_VERSION_MINOR,
              PETSC_VERSION_SUBMINOR);
}

}  // namespace

int main(int argc, char** argv) {
  using namespace ddem::cli;
  // First of all, so that the window in which SIGTERM/SIGUSR1 kill a run outright is as short
  // as it can be (docs/running.md, "Signals under mpirun"); other commands keep the defaults.
  if (argc > 1 && std::strcmp(argv[1], "run") == 0) ddem::install_stop_handlers_early();
  ddem::keep_hdf5_files_at_exit();  // before any HDF5 call
  MPI_Init(&argc, &argv);
  int rank = 0;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  if (const char* help = command_help(argc, argv)) {
    if (rank == 0) std::fputs(help, stdout);
    MPI_Finalize();
    return 0;
  }
  if (argc > 1 && std::strcmp(argv[1], "analyze") == 0)
    return finish_on_rank0(rank == 0 ? analyze_command(argc, argv) : 0);
  if (argc > 1 && std::strcmp(argv[1], "check") == 0) return check_command(argc, argv, rank);
  if (argc > 1 && std::strcmp(argv[1], "schema") == 0) return schema_command(argc, argv, rank);
  if (argc > 1 && std::strcmp(argv[1], "partition") == 0)
    return partition_command(argc, argv, rank);
  if (argc > 1 && (std::strcmp(argv[1], "generate") == 0 || std::strcmp(argv[1], "stats") == 0))
    return specimen_command(argc, argv, rank);
  const Args args = parse_args(argc, argv);
  if (args.command == "--help" || args.command == "-h" || args.command == "help") {
    if (rank == 0) std::fputs(kUsage, stdout);
    MPI_Finalize();
    return 0;
  }
  if (args.command == "--version") {
    if (rank == 0) print_version();
    MPI_Finalize();
    return 0;
  }
  if (args.command == "run") return run_in_petsc_session(args, argv[0], rank, run_command);
  if (args.command == "stability")
    return run_in_petsc_session(args, argv[0], rank, stability_command);
  if (rank == 0) {
    std::fputs(kUsage, stderr);
    print_error(args.command.empty() ? "no command given"
                                     : "unknown command '" + args.command + "'");
  }
  ddem::check_leaks_before_finalize();
  MPI_Finalize();
  return 2;
}
