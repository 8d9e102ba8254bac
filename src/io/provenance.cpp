// Provenance of a result (provenance.hpp): gathered once at a command's start, formatted for
// summary.txt, the resolved scenario and the HDF5 attributes.
#include "ddem/io/provenance.hpp"

#include <hdf5.h>
#include <metis.h>
#include <petscsys.h>
#include <petscversion.h>

#include <array>
#include <cstdio>
#include <map>

#include "ddem/parallel/collective.hpp"
#include "ddem/version.hpp"

namespace ddem {

namespace {

/// A word as a POSIX shell reads it back: unchanged if it holds only safe characters, otherwise
/// in single quotes.
std::string shell_quote(const std::string& word) {
  const std::string safe =
      "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789_./=:,+-@%";
  if (!word.empty() && word.find_first_not_of(safe) == std::string::npos) return word;
  std::string out = "'";
  for (char c : word) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

std::string mpi_version() {
  char text[MPI_MAX_LIBRARY_VERSION_STRING] = {};
  int length = 0;
  MPI_Get_library_version(text, &length);
  const std::string line(text, static_cast<std::size_t>(length));
  return line.substr(0, line.find_first_of("\n,"));
}

std::string hdf5_version() {
  unsigned major = 0, minor = 0, release = 0;
  H5get_libversion(&major, &minor, &release);
  return std::to_string(major) + "." + std::to_string(minor) + "." + std::to_string(release);
}

/// The PETSc options database ("" if PETSc is not initialised or holds none).
std::string petsc_options() {
  PetscBool initialised = PETSC_FALSE;
  if (PetscInitialized(&initialised) != 0 || !initialised) return {};
  char* all = nullptr;
  if (PetscOptionsGetAll(nullptr, &all) != 0 || all == nullptr) return {};
  std::string out(all);
  PetscFree(all);
  while (!out.empty() && out.back() == ' ') out.pop_back();
  return out;
}

/// Collective: every rank's host name, compressed to the distinct names in rank order with
/// their rank counts.
std::string gathered_hosts(MPI_Comm comm) {
  std::array<char, MPI_MAX_PROCESSOR_NAME + 1> mine{};
  int length = 0;
  MPI_Get_processor_name(mine.data(), &length);
  const auto all = all_gather_equal(comm, std::vector<decltype(mine)>{mine});
  std::vector<std::string> order;
  std::map<std::string, int> count;
  for (const auto& name : all) {
    const std::string host(name.data());
    if (count[host]++ == 0) order.push_back(host);
  }
  std::string out;
  for (const auto& host : order) {
    const int n = count[host];
    if (!out.empty()) out += ", ";
    out += host + " (" + std::to_string(n) + (n == 1 ? " rank)" : " ranks)");
  }
  return out;
}

/// Collective: rank 0's `text` on every rank.
std::string from_root(MPI_Comm comm, std::string text) {
  std::vector<char> bytes(text.begin(), text.end());
  broadcast_from_root(comm, bytes);
  return std::string(bytes.begin(), bytes.end());
}

std::string yaml_quoted(const std::string& s) {
  std::string out = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') {
      out += '\\';
      out += c;
    } else if (c == '\n') {
      out += "\\n";
    } else if (static_cast<unsigned char>(c) < 0x20) {
      char esc[8];
      std::snprintf(esc, sizeof esc, "\\x%02x", static_cast<unsigned char>(c));
      out += esc;
    } else {
      out += c;
    }
  }
  return out + "\"";
}

}  // namespace

Provenance make_provenance(MPI_Comm comm, const std::vector<std::string>& argv,
                           const std::vector<std::string>& overrides) {
  Provenance p;
  p.version = DDEM_VERSION;
  p.git_describe = DDEM_GIT_DESCRIBE;
  p.commit = DDEM_GIT_COMMIT;
  p.dirty = DDEM_GIT_DIRTY;
  p.compiler = DDEM_COMPILER;
  p.build_type = DDEM_BUILD_TYPE;
  p.cxx_flags = DDEM_CXX_FLAGS;
  p.mpi = mpi_version();
  p.petsc = std::to_string(PETSC_VERSION_MAJOR) + "." + std::to_string(PETSC_VERSION_MINOR) + "." +
            std::to_string(PETSC_VERSION_SUBMINOR);
  p.hdf5 = hdf5_version();
  p.metis = std::to_string(METIS_VER_MAJOR) + "." + std::to_string(METIS_VER_MINOR) + "." +
            std::to_string(METIS_VER_SUBMINOR);
  for (const auto& word : argv) {
    if (!p.command_line.empty()) p.command_line += ' ';
    p.command_line += shell_quote(word);
  }
  p.command_line = from_root(comm, p.command_line);
  p.overrides = overrides;
  p.petsc_options = from_root(comm, petsc_options());
  p.ranks = size_of(comm);
  p.hosts = gathered_hosts(comm);
  p.start_time = from_root(comm, utc_now());
  return p;
}

std::string provenance_text(const Provenance& p) {
  std::string out = "provenance:\n";
  for (const auto& [key, value] : p.entries()) {
    if (key == "overrides") {
      out += "  overrides:" + std::string(p.overrides.empty() ? " (none)" : "") + "\n";
      for (const auto& o : p.overrides) out += "    --set " + o + "\n";
    } else {
      out += "  " + key + ": " + value + "\n";
    }
  }
  return out;
}

std::string provenance_yaml(const Provenance& p) {
  std::string out =
      "# How this run was made (ddem provenance); the scenario reader ignores this section.\n"
      "provenance:\n";
  for (const auto& [key, value] : p.entries()) {
    if (key == "overrides") {
      out += "  overrides:" + std::string(p.overrides.empty() ? " []" : "") + "\n";
      for (const auto& o : p.overrides) out += "    - " + yaml_quoted(o) + "\n";
    } else if (key == "ranks") {
      out += "  ranks: " + value + "\n";
    } else {
      out += "  " + key + ": " + yaml_quoted(value) + "\n";
    }
  }
  return out;
}

}  // namespace ddem
