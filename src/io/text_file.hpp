#pragma once
// Small text-file helpers shared by the output writers (internal to the library).
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>
#include <system_error>

#include "ddem/io/scenario.hpp"
#include "ddem/parallel/collective.hpp"

namespace ddem {

/// Shortest-safe decimal text of a double that reads back to the same bits (%.17g).
inline std::string exact_decimal(double v) {
  char text[32];
  std::snprintf(text, sizeof text, "%.17g", v);
  return text;
}

/// Writes `text` to `<path>.tmp` and renames it to `path`, so that `path` is always a whole
/// file (the previous one stays if the write fails). Throws OutputError naming the file (`what`
/// describes it) and the system's reason on failure, having removed `<path>.tmp`. One process.
inline void write_text_atomically(const std::filesystem::path& path, const std::string& text,
                                  const std::string& what) {
  const std::filesystem::path tmp = path.string() + ".tmp";
  errno = 0;
  std::FILE* out = std::fopen(tmp.c_str(), "w");
  int err = out == nullptr ? errno : 0;
  if (out != nullptr) {
    if (std::fwrite(text.data(), 1, text.size(), out) != text.size() || std::fflush(out) != 0)
      err = errno != 0 ? errno : EIO;
    if (std::fclose(out) != 0 && err == 0) err = errno != 0 ? errno : EIO;
  }
  if (err != 0) {  // a full disk, say: no .tmp is left behind
    std::error_code ignored;
    std::filesystem::remove(tmp, ignored);
    throw OutputError("cannot write " + what + " '" + path.string() + "': " + std::strerror(err));
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) {
    std::error_code ignored;
    std::filesystem::remove(tmp, ignored);
    throw OutputError("cannot rename '" + tmp.string() + "' to '" + path.string() +
                      "': " + ec.message());
  }
}

/// Collective: rank 0 writes `text` as write_text_atomically does; every rank throws the same
/// OutputError if that fails.
inline void write_text_on_rank0(MPI_Comm comm, const std::filesystem::path& path,
                                const std::string& text, const std::string& what) {
  std::string error;
  if (rank_of(comm) == 0) {
    try {
      write_text_atomically(path, text, what);
    } catch (const OutputError& e) {
      error = e.what();
    }
  }
  error = broadcast_error(comm, std::move(error));
  if (!error.empty()) throw OutputError(error);
}

}  // namespace ddem
