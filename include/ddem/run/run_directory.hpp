#pragma once
// An output directory owned by one run (docs/running.md, "Output directories"): the checks made
// before anything is written (paths writable, no other run's files, no lock), the lock file
// `.ddem.lock` created atomically, and the run id that ties the directory, its summary and its
// checkpoint together. Everything here runs on rank 0; the callers share the outcome.
#include <filesystem>
#include <string>
#include <vector>

#include "ddem/io/scenario.hpp"

namespace ddem {

/// The name of the lock file inside an output directory.
inline constexpr const char* kLockFile = ".ddem.lock";

/// A new random run id (16 hex digits).
std::string new_run_id();

/// The run id recorded in `directory`/scenario.resolved.yaml ("# ddem run id: ID", its first
/// line); empty if the file or the line is missing.
std::string directory_run_id(const std::string& directory);

/// The files of an earlier run that `scenario` would write or replace in its output directory
/// (the files ddem writes: scenario.resolved.yaml, series.csv, particles.xdmf, summary.txt,
/// timings.csv, macro.csv, specimen_stats.csv, broken_bonds.{h5,xdmf}, snapshots/snap_*.h5, the
/// checkpoint, and their *.tmp), those that exist. Nothing else in the directory is listed.
std::vector<std::filesystem::path> existing_run_files(const Scenario& scenario);

/// The message of an output.directory or checkpoint.file that cannot be written (a file in the
/// way, a directory that is not writable, `snapshots` not a directory, a checkpoint in a
/// missing directory or that is a directory); empty when writing there can work. Writes nothing.
std::string output_path_error(const Scenario& scenario);

/// The message of a lock held on `directory` by a run that may be going; empty without a lock
/// or with a stale one (its process gone on this host), which RunLock::acquire() removes with a
/// warning naming the lock file.
std::string lock_error(const std::string& directory);

/// What a run into its output directory has to find there.
struct DirectoryClaim {
  bool restart = false;    ///< continuing a checkpoint
  bool overwrite = false;  ///< --overwrite: remove an earlier run's files first
  std::string run_id;      ///< the id of this run (a restart: the checkpoint's)
  std::string checkpoint;  ///< a restart: the checkpoint file it continues
};

/// The message refusing `claim` on the scenario's directory: another run's files without
/// --overwrite, or a restart whose checkpoint belongs to another run; empty when the run may go.
std::string ownership_error(const Scenario& scenario, const DirectoryClaim& claim);

/// The lock of one run on its output directory: created with O_CREAT | O_EXCL holding
/// "pid host run-id", removed by the destructor. acquire() creates the directory if needed.
class RunLock {
 public:
  RunLock() = default;
  ~RunLock();
  RunLock(const RunLock&) = delete;
  RunLock& operator=(const RunLock&) = delete;

  /// Takes the lock (removing a stale one, with a warning on stderr); returns the message if
  /// the directory is locked or cannot be created.
  std::string acquire(const std::string& directory, const std::string& run_id);
  void release();

 private:
  std::filesystem::path path_;
};

/// Removes the files of existing_run_files() (and `snapshots/` if it is then empty); returns
/// the message of the first failure, empty on success.
std::string remove_run_files(const Scenario& scenario);

}  // namespace ddem
