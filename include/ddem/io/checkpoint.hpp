#pragma once
// Checkpoint files (infrastructure): the complete state of a run in one HDF5 file, written
// collectively and atomically, read back on any number of ranks.
//
// Layout (format "ddem checkpoint", version 2). Root attributes: format, version, step, time (s),
// dt, dt_critical (s), n_particles, ranks (that wrote it), scheme, bonds_broken, rebuilds,
// energy_initial, energy_input (J, the instability check's budget), max_energy_ratio (the
// runner's running maximum), run_id (the run's id, docs/running.md), header_checksum (uint64 over
// the twelve numbers, the scheme and the run id). Datasets: scenario (bytes: the resolved scenario
// YAML); particles/{id, radius, mass, fix, n_contacts, n_broken, x0, x, v, w, force, torque,
// strain, stress}; contacts/{ids (N x 2), state, d0, f_te} (every pair with a history, once);
// wall_springs/{wall, id, spring}. Every dataset has a uint64 attribute `checksum`
// (h5::rows_checksum: per-row hashes keyed by the global row index, combined by XOR, so that
// ranks verify it from their slices with one reduction). Rows are in the writers' rank order;
// readers redistribute them by id.
#include <mpi.h>

#include <cstdint>
#include <string>
#include <vector>

#include "ddem/core/contacts.hpp"
#include "ddem/core/particles.hpp"
#include "ddem/io/provenance.hpp"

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
  /// Writing: this rank's owned particles. Reading: the reader's block of ids, [N r / P,
  /// N (r + 1) / P) on rank r of P, in id order (all particles for read_checkpoint).
  ParticleStore particles;
  std::int64_t first_id = 0;  ///< reading: the id of particles[0]
  /// Writing: the pairs this rank is responsible for (each pair on exactly one rank).
  /// Reading: the pairs with an end in the block, sorted by (gid_a, gid_b).
  std::vector<ContactRecord> contacts;
  /// Writing as contacts. Reading: the springs of the block's particles, in file order.
  std::vector<WallSpringRecord> wall_springs;
};

/// Collective: writes `local` (each rank its share) to `path` through `path.tmp` and a rename by
/// rank 0, after an fsync, so that `path` is always either the previous complete checkpoint or
/// the new complete one. Scalars are taken from rank 0. Throws std::runtime_error (on every
/// rank) naming the file if anything fails; the previous checkpoint is then left untouched.
/// `provenance`, if given, becomes the root attributes provenance_* (provenance.hpp).
void write_checkpoint(MPI_Comm comm, const std::string& path, const CheckpointData& local,
                      const Provenance* provenance = nullptr);

/// Collective: each rank reads its slice of the rows of every table (a hyperslab, N / P rows),
/// verifies the checksums (one XOR reduction), checks the rows, and the records then move to
/// the ranks of the id blocks (see CheckpointData): O(N / P) memory and reading per rank.
/// Throws InputError on every rank, with the message of the lowest rank that found a problem
/// (naming the file, and the dataset or row), for a missing, non-HDF5, truncated or foreign
/// file, a version this build does not know, a checksum that fails (a flipped byte, an edited
/// scenario), non-finite values (a damaged file), ids that are not a permutation, or other
/// inconsistent contents.
CheckpointData read_checkpoint_slice(MPI_Comm comm, const std::string& path);

/// The whole checkpoint on the calling rank alone (read_checkpoint_slice on MPI_COMM_SELF):
/// every particle in id order, every pair, every spring. For tests and tools; a run restarts
/// with read_checkpoint_slice.
CheckpointData read_checkpoint(const std::string& path);

}  // namespace ddem
