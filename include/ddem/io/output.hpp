#pragma once
// Output infrastructure (knows no physics): parallel HDF5 snapshots with an XDMF index for
// ParaView, and a CSV time series written by rank 0.
#include <mpi.h>

#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include "ddem/core/particles.hpp"
#include "ddem/io/provenance.hpp"

namespace ddem {

/// Call first thing in a program that writes outputs (before any HDF5 call): HDF5 then leaves
/// files open at exit. A writer that failed (a full disk) leaves its file open on purpose,
/// since the ranks can no longer close it together (see OutputError).
void keep_hdf5_files_at_exit();

/// True once a writer of this process failed in the middle of an HDF5 file and left it open:
/// HDF5 would try to close it collectively in MPI_Finalize and wait forever, so the program
/// must end with MPI_Abort instead (after its one message).
bool hdf5_file_left_open();

/// Writes one HDF5 file per snapshot, `<dir>/snapshots/snap_<step>.h5`, each holding the owned
/// particles of every rank (collective, each rank its own contiguous slab; rank order), and keeps
/// `<dir>/particles.xdmf` as a temporal collection of all snapshots written so far (rewritten
/// atomically after each snapshot, so it is valid if the run stops at any point).
/// Datasets (N = global particle count): id (N, int64), position, displacement (x - x0),
/// velocity, angular_velocity (N x 3, double), radius (N), stress, strain (N x 6, Voigt order
/// xx yy zz xy yz xz, tensor shear), contacts, broken_bonds (N, int32); attributes time (s), step.
/// For ParaView only, each file also holds stress_xdmf, strain_xdmf (N x 6, the XDMF Tensor6
/// order xx xy xz yy yz zz) and connectivity (N, int64, 0..N-1: the Xdmf3 reader builds no
/// Polyvertex cells without it). Root attributes: time (double), step, n_particles (int64).
/// A file is written as `<name>.tmp` and renamed once complete, so a final name is never a
/// half-written file.
class SnapshotWriter {
 public:
  /// Collective: rank 0 creates `<dir>/snapshots/`; every rank throws std::runtime_error if
  /// that fails. The communicator must outlive the writer, and so must `provenance`, which (if
  /// given) every file carries as root attributes provenance_* (provenance.hpp).
  SnapshotWriter(MPI_Comm comm, std::string directory, const Provenance* provenance = nullptr);
  /// Collective over comm. Throws std::runtime_error naming the file if HDF5 fails, and
  /// std::invalid_argument (on every rank) if any rank's store has fields shorter than n_owned.
  /// Writing a step again replaces that snapshot.
  void write(const ParticleStore& particles, double time, std::int64_t step);
  int count() const { return static_cast<int>(entries_.size()); }
  /// Collective, for a restarted run: adopts the snapshots already in the directory up to
  /// `max_step` into the XDMF index and deletes later ones (they belong to the trajectory the
  /// restart replaces). Throws std::runtime_error (on every rank) if one cannot be read.
  void resume(std::int64_t max_step);

 private:
  struct Entry {
    std::string file;  // relative to directory
    double time;
    std::int64_t n_global;
  };
  /// Rank 0 only: rewrites particles.xdmf listing `entries` (via a .tmp file and a rename).
  void write_xdmf(const std::vector<Entry>& entries) const;
  MPI_Comm comm_;
  int rank_ = 0;
  std::string directory_;
  const Provenance* provenance_ = nullptr;
  std::vector<Entry> entries_;
};

/// CSV time series: a header line of column names, then one row per call, flushed each row
/// so that a run stopped at any point leaves a readable file. Only rank 0 touches the file;
/// other ranks' calls are no-ops.
class TimeSeriesWriter {
 public:
  /// Collective (so that every rank throws OutputError, naming the path and the reason, if
  /// rank 0 cannot create the file). Column names must be non-empty and free of commas, quotes and
  /// line breaks (std::invalid_argument otherwise).
  TimeSeriesWriter(MPI_Comm comm, const std::string& path, std::vector<std::string> columns);
  /// Continues an existing file (a restarted run): if it has the same header, keeps the rows
  /// whose value in `column` is at most `max_value` and appends after them; otherwise starts a
  /// new file. Collective.
  struct Continue {
    std::string column;
    double max_value;
  };
  TimeSeriesWriter(MPI_Comm comm, const std::string& path, std::vector<std::string> columns,
                   const Continue& resume);
  ~TimeSeriesWriter();
  TimeSeriesWriter(const TimeSeriesWriter&) = delete;
  TimeSeriesWriter& operator=(const TimeSeriesWriter&) = delete;
  /// Collective. values.size() must equal the number of columns (std::invalid_argument
  /// otherwise, on every rank). Values are written with %.10g; a failed write (a full disk)
  /// throws OutputError on every rank, naming the file and the reason.
  void row(const std::vector<double>& values);

 private:
  MPI_Comm comm_;
  int rank_ = 0;
  std::string path_;
  std::size_t n_columns_ = 0;
  std::FILE* file_ = nullptr;
};

}  // namespace ddem
