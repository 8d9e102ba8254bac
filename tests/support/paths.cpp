#include <mpi.h>

#include <cstdio>
#include <filesystem>

#include "test_paths.hpp"

namespace ddem::test {

std::string source_path(const std::string& relative) {
  return std::string(DDEM_SOURCE_DIR) + "/" + relative;
}

std::string scratch_dir(const std::string& name) {
  int size = 1, rank = 0;
  MPI_Comm_size(MPI_COMM_WORLD, &size);
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  const auto dir = std::filesystem::path(DDEM_BINARY_DIR) / "test-scratch" /
                   (name + "_np" + std::to_string(size));
  if (rank == 0) {
    std::filesystem::remove_all(dir);
    std::filesystem::create_directories(dir);
  }
  MPI_Barrier(MPI_COMM_WORLD);
  return dir.string();
}

std::string exact(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

}  // namespace ddem::test
