#pragma once
// What the subcommands of the ddem program share: the arguments of `run` and `stability`, number
// arguments, the error line and the end of an MPI (and PETSc) session with one exit code.
#include <string>
#include <vector>

namespace ddem::cli {

/// Arguments of `ddem run` and `ddem stability` (see the usage text in ddem.cpp).
struct Args {
  std::string command, scenario;
  std::vector<std::string> overrides;
  bool quiet = false;
  bool overwrite = false;  ///< run: remove an earlier run's files from output.directory
  std::vector<std::string> petsc;
  std::string csv;
  std::string restart;
  int iterations = 3000;
  long long max_particles = 0;  ///< --max-particles N (0: the default limit)
  std::string error;
  std::vector<std::string> argv;  ///< the whole command line, for the provenance
};

/// Parses argv[1..]: argv[1] is the command. A bad argument leaves its message in `error`.
Args parse_args(int argc, char** argv);

/// A finite number given on the command line for `option`; InputError otherwise.
double parse_number_arg(const std::string& option, const char* text);

/// InputError naming `option` unless a file can be written at `path` (its directory exists and
/// is writable, `path` is not a directory); checked before any work, writes nothing.
void check_writable_file(const std::string& option, const std::string& path);

/// --max-particles N: a count >= 1; InputError otherwise.
long long parse_max_particles(const char* text);

/// "ddem: error: MESSAGE" on stderr.
void print_error(const std::string& message);

/// Collective, after an OutputError that every rank caught: HDF5 would close a half-written
/// file in MPI_Finalize, collectively, and wait forever; if any rank holds one, every rank ends
/// the job here with MPI_Abort (after rank 0's message is out, which the caller printed).
void abort_if_hdf5_file_left_open();

/// Ends a command that ran on rank 0 only: every rank returns rank 0's code (collective; MPI is
/// finalised).
int finish_on_rank0(int code);

/// A command run inside a PETSc session on every rank. It sets `check_leaks` to false to skip
/// the leak check before PETSc and MPI are finalised.
using PetscCommand = int (*)(const Args& args, int rank, bool& check_leaks);

/// Checks `args` (exit code 2 with a message), starts PETSc with the options after "--", runs
/// `command` and finalises PETSc and MPI. Bad input (InputError) is reported once, by rank 0,
/// with exit code 2; any other error aborts all ranks.
int run_in_petsc_session(const Args& args, const char* program, int rank, PetscCommand command);

}  // namespace ddem::cli
