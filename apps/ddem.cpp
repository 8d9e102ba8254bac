// ddem command-line program: dispatch to the subcommands (commands.hpp).
//   ddem run SCENARIO.yaml [--set path.to.key=value ...] [--quiet] [-- PETSc options]
#include <mpi.h>

#include <cstdio>
#include <cstring>
#include <string>

#include "commands.hpp"
#include "ddem/core/leak_check.hpp"

namespace {

const char* kUsage =
    "usage: ddem run SCENARIO.yaml [--set path.to.key=value ...] [--quiet] [-- PETSc options]\n"
    "       ddem run --restart CHECKPOINT.h5 [--set ...] [--quiet] [-- PETSc options]\n"
    "       ddem stability SCENARIO.yaml [--set ...] [--csv PATH] [--iterations N]\n"
    "       ddem generate SCENARIO.yaml --out FILE.{csv,h5} [--set ...] [--gap-tolerance T]\n"
    "                     [--quiet]\n"
    "       ddem stats FILE.{csv,h5} [--gap-tolerance T]\n"
    "                  [--cylinder D H | --box X0 Y0 Z0 X1 Y1 Z1 | --bounding-cylinder]\n"
    "       ddem analyze RUN_DIR [--range LO HI] [--strain bagi|plate] [--json FILE]\n"
    "       ddem --help | --version\n"
    "\n"
    "  run        run the scenario to time.end, writing into output.directory\n"
    "  stability  estimate the spectral radius of the lagged scheme's iteration matrix at t = 0\n"
    "             (Eq. 38-41), the stable range of E_p and a relaxation factor\n"
    "  --restart  continue a checkpointed run, on any number of ranks; the scenario is the\n"
    "             checkpoint's, output goes beside the checkpoint; --set may change time.end,\n"
    "             output.*, checkpoint.*, partition.*, instability.* and title\n"
    "  generate   build the scenario's specimen, print its statistics (Table 2) and write it\n"
    "  stats      statistics of a particle file; porosity in the given domain (m; cylinder\n"
    "             axis z, bottom centre at the origin), default the spheres' bounding box;\n"
    "             gap tolerance default 0.05 (contacts: gap <= T (rho_i + rho_j) / 2)\n"
    "  analyze    E and nu of a run with a `macro` section over the linear range (default plate\n"
    "             stress 10-50% of the peak; --range: axial strains, compression positive),\n"
    "             their dimensionless forms, Voigt's estimates and the peak stress; --json FILE\n"
    "             also writes every printed value to FILE (JSON, full precision)\n"
    "  --set      override any scenario key (YAML value syntax), repeatable\n"
    "  --quiet    no progress or summary on the terminal\n"
    "  --         everything after goes to PETSc (used by the converged scheme)\n";

}  // namespace

int main(int argc, char** argv) {
  using namespace ddem::cli;
  MPI_Init(&argc, &argv);
  int rank = 0;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  if (argc > 1 && std::strcmp(argv[1], "analyze") == 0)
    return finish_on_rank0(rank == 0 ? analyze_command(argc, argv) : 0);
  if (argc > 1 && (std::strcmp(argv[1], "generate") == 0 || std::strcmp(argv[1], "stats") == 0))
    return specimen_command(argc, argv, rank);
  const Args args = parse_args(argc, argv);
  if (args.command == "--help" || args.command == "-h" || args.command == "help") {
    if (rank == 0) std::fputs(kUsage, stdout);
    MPI_Finalize();
    return 0;
  }
  if (args.command == "--version") {
    if (rank == 0) std::printf("ddem 0.1.0\n");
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
