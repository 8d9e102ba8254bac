#pragma once
// Bond failure log (infrastructure, knows no physics beyond the record): every bond breakage as
// an event, gathered to rank 0 and written as `<dir>/broken_bonds.h5` with an XDMF index
// `<dir>/broken_bonds.xdmf`, so that ParaView shows the failure pattern growing over time
// (the paper's Figures 16 and 18) and Python reads one flat table.
#include <mpi.h>

#include <cstdint>
#include <string>
#include <vector>

#include "ddem/core/vec3.hpp"
#include "ddem/io/provenance.hpp"

namespace ddem {

/// One bond breakage (Eq. 20-21), recorded once, by the rank owning the lower-id particle.
struct BondBreak {
  std::int64_t step = 0;
  double time = 0;                  ///< s, the end of the step in which the bond failed
  std::int64_t id_a = 0, id_b = 0;  ///< global particle ids, id_a < id_b
  Vec3 point;                       ///< contact point: centre of a plus rho_a along the normal, m
  Vec3 normal;                      ///< unit normal from a to b
  double normal_force = 0;          ///< bond normal force at failure, compression positive, N
  double shear_force = 0;           ///< magnitude of the bond tangential force at failure, N
  std::int32_t mode = 0;            ///< 1 tensile (Eq. 20), 2 shear (Eq. 21), 3 both at once
};

/// File layout of broken_bonds.h5 (M events sorted by step, then id_a, id_b; F frames):
/// step, id_a, id_b (M, int64), time, normal_force, shear_force (M, double), mode (M, int32),
/// point, normal (M x 3, double), connectivity (M, int64, 0..M-1, for ParaView's Polyvertex);
/// frames/step, frames/count (F, int64), frames/time (F, double): frame k shows the first
/// count[k] events. Root attribute n_events (int64). Written to a .tmp file and renamed, so the
/// file on disk is always whole.
class BrokenBondWriter {
 public:
  /// Collective. The communicator must outlive the writer, and so must `provenance`, which (if
  /// given) the file carries as root attributes provenance_* (provenance.hpp).
  BrokenBondWriter(MPI_Comm comm, std::string directory, const Provenance* provenance = nullptr);
  /// Local, no communication: events found on this rank since the last write.
  void add(std::vector<BondBreak> events);
  /// Collective: gathers the pending events to rank 0, adds a frame at (time, step) unless
  /// `new_frame` is false (a checkpoint's flush) and rewrites both files. Throws
  /// std::runtime_error (on every rank) naming the file if writing fails.
  void write(double time, std::int64_t step, bool new_frame = true);
  /// Collective, for a restarted run: rank 0 reads the directory's broken_bonds.h5 if there is
  /// one and keeps the events and frames up to `max_step` (a missing file starts an empty log).
  /// Throws std::runtime_error (on every rank) if the file exists but cannot be read.
  void resume(std::int64_t max_step);
  /// Events held on rank 0 (0 elsewhere).
  std::size_t count() const { return events_.size(); }

 private:
  struct Frame {
    std::int64_t step;
    double time;
    std::int64_t count;
  };
  void write_files() const;  // rank 0
  MPI_Comm comm_;
  int rank_ = 0;
  std::string directory_;
  const Provenance* provenance_ = nullptr;
  std::vector<BondBreak> pending_;  // this rank, not yet gathered
  std::vector<BondBreak> events_;   // rank 0: every event so far, sorted
  std::vector<Frame> frames_;       // rank 0
};

}  // namespace ddem
