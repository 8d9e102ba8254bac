#pragma once
// How a result was made: the build (version, git commit and dirty flag, compiler and flags), the
// libraries (MPI, PETSc, HDF5, METIS), the invocation (command line, every --set, PETSc options,
// ranks, hosts) and the wall-clock start and end. Built once at the start of a command
// (make_provenance) and written by every writer: summary.txt, the resolved scenario (a
// `provenance:` section, which the scenario reader accepts and ignores) and the root attributes
// `provenance_<key>` of every HDF5 file (docs/output.md).
#include <mpi.h>

#include <ctime>
#include <string>
#include <utility>
#include <vector>

namespace ddem {

struct Provenance {
  std::string version;       ///< project version, e.g. 0.1.0
  std::string git_describe;  ///< `git describe --always --dirty` of the build's source tree
  std::string commit;        ///< full hash of the built commit, or "unknown"
  std::string dirty;         ///< "yes" (uncommitted changes were built), "no" or "unknown"
  std::string compiler, build_type, cxx_flags;
  std::string mpi, petsc, hdf5, metis;  ///< library versions
  std::string command_line;             ///< argv, each word shell-quoted where needed
  std::vector<std::string> overrides;   ///< every --set, in order (path.to.key=value)
  std::string petsc_options;            ///< the PETSc options database at the start, or ""
  int ranks = 1;
  std::string hosts;  ///< host names with their rank counts, e.g. "n01 (4 ranks), n02 (4 ranks)"
  std::string start_time;  ///< UTC, ISO 8601 (2026-12-15T01:02:03Z)
  std::string end_time;    ///< UTC, ISO 8601; empty until the command ends
  /// ddem run: the scheme that ran; for `scheme: auto` the choice made at t = 0, rho(B) and
  /// why ("" for the other commands).
  std::string scheme;

  /// (key, value) in a fixed order, every key always present (the overrides joined by
  /// newlines, the rank count in decimal, an empty end time while running).
  std::vector<std::pair<std::string, std::string>> entries() const;
};

// Inline, as the specimen file writer uses it in builds without the rest of the library (the
// fuzz targets).
inline std::vector<std::pair<std::string, std::string>> Provenance::entries() const {
  std::string sets;
  for (const auto& o : overrides) {
    if (!sets.empty()) sets += '\n';
    sets += o;
  }
  return {{"version", version},
          {"git_describe", git_describe},
          {"commit", commit},
          {"dirty", dirty},
          {"compiler", compiler},
          {"build_type", build_type},
          {"cxx_flags", cxx_flags},
          {"mpi", mpi},
          {"petsc", petsc},
          {"hdf5", hdf5},
          {"metis", metis},
          {"command_line", command_line},
          {"overrides", sets},
          {"petsc_options", petsc_options},
          {"ranks", std::to_string(ranks)},
          {"hosts", hosts},
          {"start_time", start_time},
          {"end_time", end_time},
          {"scheme", scheme}};
}

/// Collective: the provenance of a command started with `argv` (argv[0] included; empty for a
/// program that embeds the library) and `overrides`, on the ranks of comm. Every rank gets the
/// same values (host names gathered, rank 0's clock). Reads the PETSc options if PETSc is
/// initialised.
Provenance make_provenance(MPI_Comm comm, const std::vector<std::string>& argv,
                           const std::vector<std::string>& overrides);

/// The current UTC time, ISO 8601 with seconds.
inline std::string utc_now() {
  const std::time_t now = std::time(nullptr);
  std::tm utc{};
  gmtime_r(&now, &utc);
  char text[32];
  std::strftime(text, sizeof text, "%Y-%m-%dT%H:%M:%SZ", &utc);
  return text;
}

/// summary.txt's block: "provenance:" then one "  key: value" line per entry (an override per
/// line).
std::string provenance_text(const Provenance& p);

/// The resolved scenario's section: a `provenance:` YAML map of the entries (strings quoted,
/// overrides a list), to append after the scenario's own keys.
std::string provenance_yaml(const Provenance& p);

}  // namespace ddem
