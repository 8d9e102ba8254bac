#pragma once
// Checkpoint files (infrastructure): the complete state of a run in one HDF5 file, written
// collectively and atomically, read back on any number of ranks.
//
// Layout (format "ddem checkpoint", version 1). Root attributes: format, version, step, time (s),
// dt, dt_critical (s), n_particles, ranks (that wrote it), scheme, bonds_broken, rebuilds,
// energy_initial, energy_input (J, the instability check's budget), max_energy_ratio (the
// runner's running maximum), run_id (the run's id, docs/running.md; absent in older files).
// Datasets: scenario (bytes: the resolved scenario YAML);
// particles/{id, radius, mass, inertia, fix, n_contacts, n_broken, x0, x, v, w, force, torque,
// strain, deformation, stress}; contacts/{id_a, id_b, state, d0, f_te} (every pair with a
// history, once); wall_springs/{wall, id, spring}. Rows are in the writers' rank order; readers
// sort by id.
#include <mpi.h>

#include <cstdint>
#include <string>
#include <vector>

#include "ddem/core/contacts.hpp"
#include "ddem/core/particles.hpp"

namespace ddem {

struct CheckpointData {
  std::int64_t step = 0;
  double time = 0, dt = 0, dt_critical = 0;  ///< s
  std::int64_t n_particles = 0;              ///< global count
  std::int64_t ranks = 0;                    ///< reading: how many ranks wrote it
  std::string scheme;
  std::int64_t bonds_broken = 0;  ///< global count so far
  std::int64_t rebuilds = 0;
  double energy_initial = 0;  ///< J, kinetic + elastic at t = 0
  double energy_input = 0;    ///< J, work of loads and walls so far
  double max_energy_ratio = 0;
  std::string scenario_yaml;  ///< resolved scenario of the run
  /// The run's id (docs/running.md, "Output directories"); empty in checkpoints written before
  /// run ids.
  std::string run_id;
  /// Writing: this rank's owned particles. Reading: all particles, in id order (id = index).
  ParticleStore particles;
  /// Writing: the pairs this rank is responsible for (each pair on exactly one rank).
  /// Reading: all pairs, sorted by (gid_a, gid_b).
  std::vector<ContactRecord> contacts;
  std::vector<WallSpringRecord> wall_springs;  ///< same convention as contacts
};

/// Collective: writes `local` (each rank its share) to `path` through `path.tmp` and a rename by
/// rank 0, after an fsync, so that `path` is always either the previous complete checkpoint or
/// the new complete one. Scalars are taken from rank 0. Throws std::runtime_error (on every
/// rank) naming the file if anything fails; the previous checkpoint is then left untouched.
void write_checkpoint(MPI_Comm comm, const std::string& path, const CheckpointData& local);

/// Reads a whole checkpoint (call on every rank that needs it; no communication). Throws
/// InputError naming the file and what is wrong for a missing, non-HDF5, truncated or foreign
/// file, a version this build does not know, or inconsistent contents.
CheckpointData read_checkpoint(const std::string& path);

}  // namespace ddem
