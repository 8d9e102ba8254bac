// Output directories owned by one run (run_directory.hpp).
#include "ddem/run/run_directory.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <random>
#include <sstream>
#include <system_error>

#include "ddem/run/runner.hpp"

namespace ddem {

namespace fs = std::filesystem;

namespace {

constexpr const char* kRunIdLine = "# ddem run id: ";

/// The files ddem writes directly into an output directory (snapshots/ and the checkpoint
/// aside).
constexpr const char* kRunFiles[] = {"scenario.resolved.yaml",
                                     "series.csv",
                                     "particles.xdmf",
                                     "summary.txt",
                                     "timings.csv",
                                     "macro.csv",
                                     "specimen_stats.csv",
                                     "broken_bonds.h5",
                                     "broken_bonds.xdmf"};

std::string host_name() {
  char name[256] = {};
  if (gethostname(name, sizeof name - 1) != 0) return "unknown";
  return name;
}

std::string in_quotes(const fs::path& p) {
  std::string out(1, '\'');
  out += p.string();
  out += '\'';
  return out;
}

bool exists_no_follow(const fs::path& p) {
  std::error_code ec;
  return fs::exists(fs::symlink_status(p, ec));
}

/// Whether a file can be created in the existing directory `dir` (access(2): the permissions
/// as the kernel grants them, a read-only file system included; nothing is created).
bool can_create_in(const fs::path& dir) { return access(dir.c_str(), W_OK | X_OK) == 0; }

/// The error of a directory `dir` that ddem would create (with its parents) and write into.
std::string directory_error(const fs::path& dir) {
  std::error_code ec;
  if (fs::exists(dir, ec)) {
    if (!fs::is_directory(dir, ec)) return in_quotes(dir) + " exists and is not a directory";
    if (!can_create_in(dir)) return "the directory " + in_quotes(dir) + " is not writable";
    return {};
  }
  fs::path up = dir;
  while (!up.empty() && !fs::exists(up, ec) && up.has_parent_path() && up.parent_path() != up)
    up = up.parent_path();
  if (up.empty() || !fs::exists(up, ec)) up = ".";
  if (!fs::is_directory(up, ec))
    return "cannot create " + in_quotes(dir) + ": " + in_quotes(up) + " is not a directory";
  if (access(up.c_str(), W_OK | X_OK) != 0)
    return "cannot create " + in_quotes(dir) + ": " + in_quotes(up) + " is not writable";
  return {};
}

/// Whether `p` lies in `dir` (lexically, both made absolute).
bool inside(const fs::path& p, const fs::path& dir) {
  const fs::path a = fs::absolute(p).lexically_normal(), d = fs::absolute(dir).lexically_normal();
  const fs::path rel = a.lexically_relative(d);
  return !rel.empty() && *rel.begin() != "..";
}

std::string checkpoint_error(const Scenario& sc) {
  const fs::path ck = checkpoint_path(sc);
  const fs::path parent = ck.has_parent_path() ? ck.parent_path() : fs::path(".");
  std::error_code ec;
  if (fs::exists(ck, ec) && !fs::is_regular_file(ck, ec))
    return in_quotes(ck) + " exists and is not a regular file";
  if (fs::exists(parent, ec) || !inside(parent, sc.output.directory)) {
    if (!fs::exists(parent, ec)) return "its directory " + in_quotes(parent) + " does not exist";
    if (!fs::is_directory(parent, ec)) return in_quotes(parent) + " is not a directory";
    if (!can_create_in(parent)) return "its directory " + in_quotes(parent) + " is not writable";
    return {};
  }
  return directory_error(parent);
}

std::string file_list(const std::vector<fs::path>& files) {
  std::string out;
  for (std::size_t k = 0; k < files.size() && k < 3; ++k)
    out += (k > 0 ? ", " : "") + files[k].filename().string();
  if (files.size() > 3) out += ", ... (" + std::to_string(files.size()) + " files)";
  return out;
}

}  // namespace

std::string new_run_id() {
  std::random_device device;
  std::uint64_t id = (static_cast<std::uint64_t>(device()) << 32) ^ device();
  id ^= static_cast<std::uint64_t>(getpid()) << 16;
  char text[17];
  std::snprintf(text, sizeof text, "%016llx", static_cast<unsigned long long>(id));
  return text;
}

std::string directory_run_id(const std::string& directory) {
  std::ifstream in(fs::path(directory) / "scenario.resolved.yaml");
  std::string line;
  if (!in || !std::getline(in, line) || line.rfind(kRunIdLine, 0) != 0) return {};
  return line.substr(std::strlen(kRunIdLine), 64);
}

std::vector<fs::path> existing_run_files(const Scenario& sc) {
  const fs::path dir = sc.output.directory;
  std::vector<fs::path> found;
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return found;
  const auto add = [&](const fs::path& p) {
    for (const fs::path& q : {p, fs::path(p.string() + ".tmp")})
      if (exists_no_follow(q) && !fs::is_directory(q, ec)) found.push_back(q);
  };
  for (const char* name : kRunFiles) add(dir / name);
  add(checkpoint_path(sc));
  const fs::path snaps = dir / "snapshots";
  if (fs::is_directory(snaps, ec))
    for (const auto& e : fs::directory_iterator(snaps, ec)) {
      const std::string name = e.path().filename().string();
      const bool snap =
          name.rfind("snap_", 0) == 0 && (name.ends_with(".h5") || name.ends_with(".h5.tmp"));
      if (snap && !e.is_directory(ec)) found.push_back(e.path());
    }
  return found;
}

std::string output_path_error(const Scenario& sc) {
  const fs::path dir = sc.output.directory;
  const std::string head = sc.where("output.directory") + ": key 'output.directory': ";
  if (dir.empty()) return head + "expected a directory path, got an empty string";
  if (std::string e = directory_error(dir); !e.empty()) return head + e;
  std::error_code ec;
  const fs::path snaps = dir / "snapshots";
  if (exists_no_follow(snaps) && !fs::is_directory(snaps, ec))
    return head + in_quotes(snaps) +
           " exists and is not a directory (ddem writes its snapshots there)";
  if (fs::is_directory(snaps, ec) && !can_create_in(snaps))
    return head + "the directory " + in_quotes(snaps) + " is not writable";
  if (std::string e = checkpoint_error(sc); !e.empty())
    return sc.where("checkpoint.file") + ": key 'checkpoint.file': " + e;
  return {};
}

namespace {

/// False if process `pid` does not exist or is a zombie: a SIGKILLed rank stays a zombie until
/// its parent reaps it, and kill(pid, 0) still succeeds on it.
bool process_alive(pid_t pid) {
  if (kill(pid, 0) != 0 && errno == ESRCH) return false;
  std::ifstream stat("/proc/" + std::to_string(pid) + "/stat");
  std::string line;
  if (!std::getline(stat, line)) return true;  // no /proc: trust kill()
  const auto close = line.rfind(')');          // the name may hold spaces and parentheses
  if (close == std::string::npos || close + 2 >= line.size()) return true;
  const char state = line[close + 2];
  return state != 'Z' && state != 'X';
}

/// The holder of a lock file: "pid host run-id" as acquire() wrote it.
struct LockHolder {
  long long pid = 0;
  std::string host, run_id, text;
  bool stale() const {  // its process is gone (or a zombie, which writes nothing), on this host
    return pid > 0 && host == host_name() && !process_alive(static_cast<pid_t>(pid));
  }
  std::string who() const {
    return "process " + std::to_string(pid) + " on host " + host +
           (run_id.empty() ? "" : ", run id " + run_id);
  }
};

LockHolder read_lock(const fs::path& lock) {
  LockHolder h;
  std::ifstream in(lock);
  std::getline(in, h.text);
  std::istringstream(h.text) >> h.pid >> h.host >> h.run_id;
  return h;
}

/// Removes the stale lock `lock` of `holder` (moved aside first, and put back if it is not the
/// one read: another run took the directory meanwhile); true if it is gone.
bool remove_stale_lock(const fs::path& lock, const LockHolder& holder) {
  const fs::path aside = lock.string() + ".stale." + std::to_string(getpid());
  if (rename(lock.c_str(), aside.c_str()) != 0) return errno == ENOENT;
  if (read_lock(aside).text != holder.text) {
    rename(aside.c_str(), lock.c_str());
    return false;
  }
  unlink(aside.c_str());
  std::fprintf(stderr,
               "ddem: warning: removed the stale lock '%s' of a run that is no longer running "
               "(%s)\n",
               lock.c_str(), holder.who().c_str());
  return true;
}

}  // namespace

std::string lock_error(const std::string& directory) {
  const fs::path lock = fs::path(directory) / kLockFile;
  if (!exists_no_follow(lock)) return {};
  const LockHolder h = read_lock(lock);
  if (h.stale()) return {};  // taken over by RunLock::acquire, with a warning
  return "output.directory " + in_quotes(directory) + " is in use by another run (" + h.who() +
         "; lock file " + in_quotes(lock) +
         "): wait for it to end, or choose another directory (a lock left by a run killed on "
         "another host: remove it by hand)";
}

std::string ownership_error(const Scenario& sc, const DirectoryClaim& claim) {
  const std::vector<fs::path> files = existing_run_files(sc);
  if (files.empty()) return {};
  const std::string dir = in_quotes(sc.output.directory);
  const std::string other = directory_run_id(sc.output.directory);
  const std::string of_run = other.empty() ? "" : " (run id " + other + ")";
  if (!claim.restart) {
    if (claim.overwrite) return {};
    return "output.directory " + dir + " holds the files of another run" + of_run + ": " +
           file_list(files) +
           "; choose a new directory, continue that run with --restart, or pass --overwrite to "
           "remove those files (only the files ddem writes)";
  }
  if (other == claim.run_id) return {};
  // A checkpoint alone (copied into an empty directory) leaves nothing to mix.
  bool only_checkpoint = true;
  const fs::path ck = fs::absolute(checkpoint_path(sc)).lexically_normal();
  for (const fs::path& f : files)
    only_checkpoint =
        only_checkpoint && (fs::absolute(f).lexically_normal() == ck ||
                            fs::absolute(f).lexically_normal() == ck.string() + ".tmp");
  if (only_checkpoint) return {};
  return "checkpoint '" + claim.checkpoint + "': it belongs to run " +
         (claim.run_id.empty() ? "(no id)" : claim.run_id) + ", but output.directory " + dir +
         " holds the files of " + (other.empty() ? "another run" : "run " + other) + " (" +
         file_list(files) +
         "); continue a run in its own directory, or give a new one with --set "
         "output.directory=DIR";
}

RunLock::~RunLock() { release(); }

std::string RunLock::acquire(const std::string& directory, const std::string& run_id) {
  std::error_code ec;
  fs::create_directories(directory, ec);
  if (ec) return "output.directory '" + directory + "': cannot create it: " + ec.message();
  const fs::path lock = fs::path(directory) / kLockFile;
  int fd = open(lock.c_str(), O_CREAT | O_EXCL | O_WRONLY, 0644);
  if (fd < 0 && errno == EEXIST) {
    const LockHolder h = read_lock(lock);
    if (h.stale() && remove_stale_lock(lock, h))
      fd = open(lock.c_str(), O_CREAT | O_EXCL | O_WRONLY, 0644);
    else
      errno = EEXIST;
  }
  if (fd < 0) {
    if (errno == EEXIST) {
      const std::string held = lock_error(directory);
      return held.empty() ? "output.directory '" + directory + "' is in use by another run" : held;
    }
    return "output.directory '" + directory + "': cannot create the lock file '" + lock.string() +
           "': " + std::strerror(errno);
  }
  const std::string text = std::to_string(getpid()) + " " + host_name() + " " + run_id + "\n";
  const bool ok = write(fd, text.data(), text.size()) == static_cast<ssize_t>(text.size());
  close(fd);
  path_ = lock;
  if (!ok) {
    release();
    return "output.directory '" + directory + "': cannot write the lock file '" + lock.string() +
           "'";
  }
  return {};
}

void RunLock::release() {
  if (path_.empty()) return;
  unlink(path_.c_str());
  path_.clear();
}

std::string remove_run_files(const Scenario& sc) {
  std::error_code ec;
  for (const fs::path& f : existing_run_files(sc)) {
    fs::remove(f, ec);
    if (ec) return "--overwrite: cannot remove '" + f.string() + "': " + ec.message();
  }
  const fs::path snaps = fs::path(sc.output.directory) / "snapshots";
  if (fs::is_directory(snaps, ec) && fs::is_empty(snaps, ec)) fs::remove(snaps, ec);
  return {};
}

}  // namespace ddem
