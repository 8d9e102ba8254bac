#pragma once
#include <string>

namespace ddem::test {
/// Absolute path of a file in the source tree, e.g. source_path("examples/x.yaml").
std::string source_path(const std::string& relative);
/// A fresh scratch directory under the build tree, unique per test name and rank count.
std::string scratch_dir(const std::string& name);
/// Exact decimal text of a double (%.17g), for building scenario text in tests; std::to_string
/// would round to six decimals.
std::string exact(double v);
}  // namespace ddem::test
