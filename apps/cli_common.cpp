// Shared command-line plumbing of the ddem program (cli_common.hpp).
#include "cli_common.hpp"

#include <mpi.h>
#include <petscsys.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>

#include "ddem/core/leak_check.hpp"
#include "ddem/io/output.hpp"
#include "ddem/io/scenario.hpp"

namespace ddem::cli {

Args parse_args(int argc, char** argv) {
  Args a;
  a.argv.assign(argv, argv + argc);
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
    } else if (arg == "--restart") {
      if (k + 1 >= argc) {
        a.error = "--restart needs a checkpoint file";
        return a;
      }
      a.restart = argv[++k];
    } else if (arg == "--csv" && k + 1 < argc) {
      a.csv = argv[++k];
    } else if (arg == "--iterations" && k + 1 < argc) {
      const std::string v = argv[++k];
      char* end = nullptr;
      const long n = std::strtol(v.c_str(), &end, 10);
      if (end == v.c_str() || *end != '\0' || n < 10 || n > 1000000) {
        a.error = "--iterations: expected an integer in [10, 1000000], got '" + v + "'";
        return a;
      }
      a.iterations = static_cast<int>(n);
    } else if (arg == "--max-particles" && k + 1 < argc) {
      try {
        a.max_particles = parse_max_particles(argv[++k]);
      } catch (const InputError& e) {
        a.error = e.what();
        return a;
      }
    } else if (arg == "--overwrite") {
      a.overwrite = true;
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

double parse_number_arg(const std::string& option, const char* text) {
  char* end = nullptr;
  const double v = std::strtod(text, &end);
  if (end == text || *end != '\0' || !std::isfinite(v))
    throw ddem::InputError(option + ": expected a number, got '" + text + "'");
  return v;
}

void check_writable_file(const std::string& option, const std::string& path) {
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::path p(path);
  const fs::path dir = p.has_parent_path() ? p.parent_path() : fs::path(".");
  std::string problem;
  if (path.empty())
    problem = "expected a file name";
  else if (fs::is_directory(p, ec))
    problem = "it is a directory";
  else if (!fs::is_directory(dir, ec))
    problem = "its directory '" + dir.string() + "' does not exist";
  else if (access(dir.c_str(), W_OK | X_OK) != 0 ||
           (fs::exists(p, ec) && access(p.c_str(), W_OK) != 0))
    problem = "it cannot be written (permissions)";
  if (!problem.empty()) throw ddem::InputError(option + " '" + path + "': " + problem);
}

long long parse_max_particles(const char* text) {
  char* end = nullptr;
  errno = 0;
  const long long n = std::strtoll(text, &end, 10);
  if (end == text || *end != '\0' || errno == ERANGE || n < 1)
    throw ddem::InputError(std::string("--max-particles: expected an integer >= 1, got '") +
                           std::string(text).substr(0, 40) + "'");
  return n;
}

void print_error(const std::string& message) {
  std::fprintf(stderr, "ddem: error: %s\n", message.c_str());
}

void abort_if_hdf5_file_left_open() {
  int left_open = hdf5_file_left_open() ? 1 : 0;
  std::fflush(stderr);
  MPI_Allreduce(MPI_IN_PLACE, &left_open, 1, MPI_INT, MPI_MAX, MPI_COMM_WORLD);
  if (left_open) MPI_Abort(MPI_COMM_WORLD, 1);
}

int finish_on_rank0(int code) {
  MPI_Bcast(&code, 1, MPI_INT, 0, MPI_COMM_WORLD);
  MPI_Finalize();
  return code;
}

namespace {

/// The message of a bad command line for `run` / `stability`, or empty.
std::string argument_error(const Args& args) {
  if (!args.error.empty()) return args.error;
  if (!args.restart.empty() && args.command != "run") return "--restart belongs to the run command";
  if (!args.restart.empty() && !args.scenario.empty())
    return "give either a scenario file or --restart CHECKPOINT, not both (a restart uses "
           "the scenario stored in the checkpoint)";
  if (args.scenario.empty() && args.restart.empty()) return args.command + " needs a scenario file";
  if (args.overwrite && args.command != "run") return "--overwrite belongs to the run command";
  if (args.overwrite && !args.restart.empty())
    return "--overwrite does not go with --restart (a restart continues its directory's run)";
  return {};
}

}  // namespace

int run_in_petsc_session(const Args& args, const char* program, int rank, PetscCommand command) {
  auto fail = [&](const std::string& msg, int code) {
    if (rank == 0) print_error(msg);
    check_leaks_before_finalize();
    MPI_Finalize();
    return code;
  };
  if (const std::string error = argument_error(args); !error.empty()) return fail(error, 2);

  // PETSc gets exactly the options after "--".
  std::vector<std::string> petsc_store = {program};
  petsc_store.insert(petsc_store.end(), args.petsc.begin(), args.petsc.end());
  std::vector<char*> petsc_argv;
  for (auto& s : petsc_store) petsc_argv.push_back(s.data());
  petsc_argv.push_back(nullptr);
  int petsc_argc = static_cast<int>(petsc_store.size());
  char** petsc_args = petsc_argv.data();
  if (PetscInitialize(&petsc_argc, &petsc_args, nullptr, nullptr) != 0)
    return fail("PETSc initialisation failed", 1);

  int code = 0;
  bool check_leaks = true;
  try {
    code = command(args, rank, check_leaks);
  } catch (const InputError& e) {
    // Every rank read the same input and failed the same way; rank 0 speaks for all.
    if (rank == 0) print_error(e.what());
    code = 2;
  } catch (const OutputError& e) {
    // A full disk, say: thrown on every rank together, with the same message.
    if (rank == 0)
      print_error(std::string(e.what()) +
                  "; the files written before are kept (the last checkpoint can be restarted "
                  "from once there is room)");
    code = 1;
    abort_if_hdf5_file_left_open();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "ddem: error (rank %d): %s\n", rank, e.what());
    PetscFinalize();
    MPI_Abort(MPI_COMM_WORLD, 1);
  }
  if (check_leaks) check_leaks_before_finalize();
  PetscFinalize();
  MPI_Finalize();
  return code;
}

}  // namespace ddem::cli
