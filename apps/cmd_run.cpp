// `ddem run`: a scenario from t = 0, or a checkpointed run continued on any number of ranks.
#include <mpi.h>

#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "commands.hpp"
#include "ddem/io/checkpoint.hpp"
#include "ddem/io/provenance.hpp"
#include "ddem/io/scenario.hpp"
#include "ddem/run/runner.hpp"

namespace ddem::cli {

const char* const kRunHelp =
    "usage: ddem run SCENARIO.yaml [--set path.to.key=value ...] [--overwrite] [--quiet]\n"
    "                [-- PETSc options]\n"
    "       ddem run --restart CHECKPOINT.h5 [--set ...] [--quiet] [-- PETSc options]\n"
    "\n"
    "Run the scenario to time.end, writing into output.directory; on N ranks with\n"
    "`mpirun -n N ddem run ...`.\n"
    "\n"
    "options:\n"
    "  --set path.to.key=value  override any scenario key (YAML value syntax), repeatable;\n"
    "                           also --set=path.to.key=value\n"
    "  --restart CHECKPOINT.h5  continue a checkpointed run, on any number of ranks; the\n"
    "                           scenario is the checkpoint's, output goes beside the checkpoint;\n"
    "                           --set may change time.end, output.*, checkpoint.*, partition.*,\n"
    "                           instability.*, title, and the scheme (scheme, lagged.*,\n"
    "                           converged.*: the run goes on from the checkpoint with another)\n"
    "  --overwrite              output.directory holds another run's files: remove them first\n"
    "                           (only the files ddem writes); without it such a run is refused\n"
    "  --max-particles N        the most particles the specimen may have (default 1e8)\n"
    "  --quiet, -q              no progress or summary on the terminal\n"
    "  -- PETSc options         everything after goes to PETSc, options prefix ddem_ (the\n"
    "                           converged scheme), e.g. -- -ddem_snes_type anderson\n"
    "  --help, -h               this help\n"
    "\n"
    "Nothing is written before every check has passed; the output directory is locked while\n"
    "the run goes (a second run into it exits 2).\n"
    "\n"
    "exit status: 0 done, 1 failure, 2 bad input (arguments, scenario, files or output\n"
    "directory), 3 unstable run, 4 stopped by a signal\n";

namespace {

// The scenario of a restart: the checkpoint's own, written beside the checkpoint unless
// output.directory is set, with only run-control keys open to --set.
ddem::Scenario restart_scenario(const ddem::CheckpointData& ck, const Args& args) {
  // Run control, and the scheme: the lagged and the converged scheme go on from the same state
  // (positions, velocities, strains, contact histories), so a run may switch at a restart.
  static const char* const kOpen[] = {"time.end",   "output.",      "checkpoint.",
                                      "partition.", "instability.", "title",
                                      "scheme",     "lagged.",      "converged."};
  for (const std::string& o : args.overrides) {
    const std::string key = o.substr(0, o.find('='));
    bool open = false;
    for (const char* prefix : kOpen) open = open || key.rfind(prefix, 0) == 0;
    if (!open)
      throw ddem::InputError("--set " + o + ": key '" + key +
                             "' cannot change on a restart (the checkpointed state was computed "
                             "with it); expected one of time.end, output.*, checkpoint.*, "
                             "partition.*, instability.*, title, scheme, lagged.*, converged.*");
  }
  std::filesystem::path dir = std::filesystem::path(args.restart).parent_path();
  if (dir.empty()) dir = ".";
  std::vector<std::string> overrides = {"output.directory=\"" + dir.string() + "\""};
  overrides.insert(overrides.end(), args.overrides.begin(), args.overrides.end());
  return ddem::parse_scenario_text(ck.scenario_yaml, args.restart + " (its stored scenario)",
                                   overrides);
}

}  // namespace

int run_command(const Args& args, int rank, bool& check_leaks) {
  RunOptions options;
  options.quiet = args.quiet;
  const Provenance provenance = make_provenance(MPI_COMM_WORLD, args.argv, args.overrides);
  options.provenance = &provenance;
  options.overwrite = args.overwrite;
  if (!args.restart.empty()) {
    // Each rank reads its slice of the checkpoint; the state is redistributed by id.
    const CheckpointData ck = read_checkpoint_slice(MPI_COMM_WORLD, args.restart);
    const Scenario sc = restart_scenario(ck, args);
    options.restart = &ck;
    options.restart_file = args.restart;
    const int code = run_scenario(MPI_COMM_WORLD, sc, options).exit_code;
    check_leaks = false;
    return code;
  }
  Scenario sc = parse_scenario(args.scenario, args.overrides);
  if (args.max_particles > 0) sc.specimen.max_particles = args.max_particles;
  if (!args.petsc.empty() && sc.scheme == Scheme::lagged && rank == 0)
    std::fprintf(stderr, "ddem: warning: PETSc options are not used by the lagged scheme\n");
  return run_scenario(MPI_COMM_WORLD, sc, options).exit_code;
}

}  // namespace ddem::cli
