#pragma once
// Small text-file helpers shared by the output writers (internal to the library).
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>
#include <system_error>

namespace ddem {

/// Shortest-safe decimal text of a double that reads back to the same bits (%.17g).
inline std::string exact_decimal(double v) {
  char text[32];
  std::snprintf(text, sizeof text, "%.17g", v);
  return text;
}

/// Writes `text` to `<path>.tmp` and renames it to `path`, so that `path` is always a whole
/// file. Throws std::runtime_error naming the file (`what` describes it) on failure, having
/// removed `<path>.tmp`.
inline void write_text_atomically(const std::filesystem::path& path, const std::string& text,
                                  const std::string& what) {
  const std::filesystem::path tmp = path.string() + ".tmp";
  {
    std::ofstream out(tmp, std::ios::trunc);
    out.write(text.data(), static_cast<std::streamsize>(text.size()));
    out.close();
    if (!out) {  // a full disk, say: no .tmp is left behind
      std::error_code ignored;
      std::filesystem::remove(tmp, ignored);
      throw std::runtime_error("cannot write " + what + " '" + tmp.string() + "'");
    }
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) {
    std::error_code ignored;
    std::filesystem::remove(tmp, ignored);
    throw std::runtime_error("cannot rename '" + tmp.string() + "' to '" + path.string() +
                             "': " + ec.message());
  }
}

}  // namespace ddem
