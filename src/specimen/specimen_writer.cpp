// Parallel writing of a distributed specimen (write_specimen_file(comm, ...) of
// include/ddem/specimen/specimen_io.hpp): HDF5 by hyperslabs with a read-back check, CSV through
// rank 0 one rank's rows at a time; both under a temporary name, renamed once whole.
#include <hdf5.h>
#include <mpi.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <limits>
#include <stdexcept>
#include <string>
#include <system_error>
#include <vector>

#include "ddem/io/scenario.hpp"
#include "ddem/parallel/collective.hpp"
#include "ddem/specimen/specimen_io.hpp"
#include "io/hdf5_io.hpp"

namespace ddem {

namespace {

// This rank's rows as CSV text (the serial writer's rows).
std::string csv_rows(const SpecimenSlice& s) {
  std::string text;
  text.reserve(100 * s.size());
  char row[128];
  for (std::size_t i = 0; i < s.size(); ++i)
    text.append(row, static_cast<std::size_t>(format_particle_csv_row(row, s.x[i], s.radius[i])));
  return text;
}

// CSV of a distributed specimen: rank 0 writes the header and its rows, then every other
// rank's rows in rank order, holding one rank's text at a time. Every rank learns the outcome.
// Written to `tmp_path`; messages name `path`, the file it becomes.
void write_csv_slices(MPI_Comm comm, const std::string& tmp_path, const std::string& path,
                      const SpecimenSlice& s) {
  const int rank = rank_of(comm), size = size_of(comm);
  constexpr int kTag = 7301;
  std::string error;
  if (rank == 0) {
    std::FILE* f = std::fopen(tmp_path.c_str(), "w");
    int err = f ? 0 : errno;
    bool ok = f && std::fputs(kParticleCsvHeader, f) >= 0;
    std::string text = csv_rows(s);
    for (int r = 0;; ++r) {
      // A failed write still receives every rank's rows: no sender is left waiting.
      if (ok && std::fwrite(text.data(), 1, text.size(), f) != text.size()) ok = false, err = errno;
      if (r + 1 == size) break;
      MPI_Status status;
      MPI_Probe(r + 1, kTag, comm, &status);
      int count = 0;
      MPI_Get_count(&status, MPI_CHAR, &count);
      text.resize(static_cast<std::size_t>(count));
      MPI_Recv(text.data(), count, MPI_CHAR, r + 1, kTag, comm, MPI_STATUS_IGNORE);
    }
    if (f && std::fclose(f) != 0 && ok) ok = false, err = errno;
    if (!f)
      error = "cannot write particle file '" + path + "': " + std::strerror(err);
    else if (!ok)  // a full disk, say
      error = "cannot write particle file '" + path + "': " + std::strerror(err ? err : EIO);
  } else {
    const std::string text = csv_rows(s);
    if (text.size() > static_cast<std::size_t>(std::numeric_limits<int>::max()))
      throw std::runtime_error("particle file '" + path + "': a rank's rows exceed 2 GB");
    MPI_Send(text.data(), static_cast<int>(text.size()), MPI_CHAR, 0, kTag, comm);
  }
  std::vector<char> message(error.begin(), error.end());
  broadcast_from_root(comm, message);
  if (!message.empty()) throw OutputError(std::string(message.begin(), message.end()));
}

}  // namespace

void write_specimen_file(MPI_Comm comm, const std::string& path, const SpecimenSlice& s,
                         const Provenance* provenance) {
  // Written under a temporary name and renamed once whole: a failure never leaves a partial
  // file under the final name, nor replaces one that was there.
  const std::string tmp = path + ".tmp";
  std::string error;
  try {
    if (!is_hdf5_path(path)) {
      write_csv_slices(comm, tmp, path, s);
    } else {
      const h5::QuietErrors quiet;
      h5::ParallelWriter out(comm, tmp, "particle file");
      out.enable_checksums();
      std::vector<double> xyz(3 * s.size());
      for (std::size_t i = 0; i < s.size(); ++i)
        for (int k = 0; k < 3; ++k) xyz[3 * i + k] = s.x[i][k];
      out.dataset("position", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, 3, s.size(), xyz.data());
      out.dataset("radius", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, 1, s.size(), s.radius.data());
      if (provenance) out.provenance(*provenance);
      out.close();
      out.verify_read_back();
    }
  } catch (const OutputError& e) {
    error = e.what();  // the same on every rank: every failure above is agreed on
  }
  if (rank_of(comm) == 0) {
    std::error_code ec;
    if (error.empty()) {
      std::filesystem::rename(tmp, path, ec);
      if (ec) error = "cannot rename '" + tmp + "' to '" + path + "': " + ec.message();
    }
    if (!error.empty()) std::filesystem::remove(tmp, ec);
  }
  std::vector<char> message(error.begin(), error.end());
  broadcast_from_root(comm, message);
  if (!message.empty()) throw OutputError(std::string(message.begin(), message.end()));
}

}  // namespace ddem
