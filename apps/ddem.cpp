// ddem command-line program.
//   ddem run SCENARIO.yaml [--set path.to.key=value ...] [--quiet] [-- PETSc options]
#include <mpi.h>
#include <petscsys.h>

#include <cstdio>
#include <cstring>
#include <exception>
#include <string>
#include <vector>

#include "ddem/runner.hpp"
#include "ddem/scenario.hpp"

namespace {

const char* kUsage =
    "usage: ddem run SCENARIO.yaml [--set path.to.key=value ...] [--quiet] [-- PETSc options]\n"
    "       ddem --help | --version\n"
    "\n"
    "  run        run the scenario to time.end, writing into output.directory\n"
    "  --set      override any scenario key (YAML value syntax), repeatable\n"
    "  --quiet    no progress or summary on the terminal\n"
    "  --         everything after goes to PETSc (used by the converged scheme)\n";

struct Args {
  std::string command, scenario;
  std::vector<std::string> overrides;
  bool quiet = false;
  std::vector<std::string> petsc;
  std::string error;
};

Args parse_args(int argc, char** argv) {
  Args a;
  int k = 1;
  if (k < argc) a.command = argv[k++];
  for (; k < argc; ++k) {
    const std::string arg = argv[k];
    if (arg == "--") {
      for (++k; k < argc; ++k) a.petsc.push_back(argv[k]);
      break;
    }
    if (arg == "--set") {
      if (k + 1 >= argc) {
        a.error = "--set needs an argument path.to.key=value";
        return a;
      }
      a.overrides.push_back(argv[++k]);
    } else if (arg.rfind("--set=", 0) == 0) {
      a.overrides.push_back(arg.substr(6));
    } else if (arg == "--quiet" || arg == "-q") {
      a.quiet = true;
    } else if (!arg.empty() && arg[0] == '-') {
      a.error = "unknown option '" + arg + "'";
      return a;
    } else if (a.scenario.empty()) {
      a.scenario = arg;
    } else {
      a.error = "unexpected argument '" + arg + "'";
      return a;
    }
  }
  return a;
}

}  // namespace

int main(int argc, char** argv) {
  MPI_Init(&argc, &argv);
  int rank = 0;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  const Args args = parse_args(argc, argv);
  auto fail = [&](const std::string& msg, int code) {
    if (rank == 0) std::fprintf(stderr, "ddem: error: %s\n", msg.c_str());
    MPI_Finalize();
    return code;
  };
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
  if (args.command != "run") {
    if (rank == 0) std::fputs(kUsage, stderr);
    return fail(
        args.command.empty() ? "no command given" : "unknown command '" + args.command + "'", 2);
  }
  if (!args.error.empty()) return fail(args.error, 2);
  if (args.scenario.empty()) return fail("run needs a scenario file", 2);

  // PETSc gets exactly the options after "--".
  std::vector<std::string> petsc_store = {argv[0]};
  petsc_store.insert(petsc_store.end(), args.petsc.begin(), args.petsc.end());
  std::vector<char*> petsc_argv;
  for (auto& s : petsc_store) petsc_argv.push_back(s.data());
  petsc_argv.push_back(nullptr);
  int petsc_argc = static_cast<int>(petsc_store.size());
  char** petsc_args = petsc_argv.data();
  if (PetscInitialize(&petsc_argc, &petsc_args, nullptr, nullptr) != 0)
    return fail("PETSc initialisation failed", 1);

  int code = 0;
  try {
    const ddem::Scenario sc = ddem::parse_scenario(args.scenario, args.overrides);
    if (!args.petsc.empty() && sc.scheme == "lagged" && rank == 0)
      std::fprintf(stderr, "ddem: warning: PETSc options are not used by the lagged scheme\n");
    code = ddem::run_scenario(MPI_COMM_WORLD, sc, args.quiet).exit_code;
  } catch (const ddem::InputError& e) {
    // Every rank read the same input and failed the same way; rank 0 speaks for all.
    if (rank == 0) std::fprintf(stderr, "ddem: error: %s\n", e.what());
    code = 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "ddem: error (rank %d): %s\n", rank, e.what());
    PetscFinalize();
    MPI_Abort(MPI_COMM_WORLD, 1);
  }
  PetscFinalize();
  MPI_Finalize();
  return code;
}
