#pragma once
// Specimen construction (infrastructure): lattice generators, the CSV particle file reader and
// the dispatch to packings (packing.hpp) and particle files (specimen_io.hpp).
// Every rank builds the same full list; global ids are the list positions.
#include <mpi.h>

#include <functional>
#include <string>
#include <vector>

#include "ddem/io/scenario.hpp"
#include "ddem/specimen/packing.hpp"
#include "ddem/specimen/specimen_io.hpp"
#include "ddem/specimen/specimen_particles.hpp"

namespace ddem {

/// Simple cubic: counts[k] particles along axis k at `spacing`. Body-centred cubic: counts[k]
/// corner points along k with cell size `spacing` (default 4 rho / sqrt 3, touching along the
/// body diagonal) plus the cell centres. Face-centred cubic: counts[k] corner points, cell size
/// default 2 sqrt 2 rho, plus face centres inside the box. Placement "centred_xy": x-y centre
/// at 0, lowest layer at z = 0; "origin": lowest corner at `origin`.
///
/// Randomised lattices (`jitter`, `radius_variation`, `seed`): if either option is non-zero, a
/// splitmix64 generator with state `seed` gives, per particle in generation order, four numbers
/// u = 2 ((x >> 11) 2^-53) - 1 in [-1, 1): u_r, u_x, u_y, u_z. Then radius = rho *
/// fma(radius_variation, u_r, 1) and centre_k = fma(jitter * spacing, u_k, centre_k), with
/// `spacing` the one used (SC centre distance, BCC/FCC cell size). Jitter is applied before
/// placement, so the placement rules hold for the jittered centres. Both 0: no draws, the perfect
/// lattice bit for bit. The result depends only on the spec (same on every machine and rank).
/// Throws InputError for an unknown type, jitter outside [0, 0.5) or radius_variation outside
/// [0, 1).
SpecimenParticles generate_lattice(const LatticeSpec& spec);

/// Turns this slice's bounding box (lo, hi) into that of all slices (collective min/max).
using BoxReduction = std::function<void(Vec3& lo, Vec3& hi)>;

/// The particles with ids in [begin, end) of generate_lattice(spec), bit for bit: positions,
/// jitter and radii are functions of the id (the random stream is indexed by it), and the
/// placement shift comes from the bounding box of all slices, which `reduce` (collective over
/// the ranks generating the other slices; empty: this slice is the whole lattice) provides.
/// Memory and time O(end - begin) plus one pass over the z layers.
SpecimenSlice generate_lattice_slice(const LatticeSpec& spec, std::int64_t begin, std::int64_t end,
                                     const BoxReduction& reduce = {});

/// Collective: this rank's block of ids [N r / P, N (r + 1) / P) of the specimen `spec`
/// describes. A lattice generates only its block; an HDF5 particle file is read by hyperslab
/// (each rank its block's rows); a CSV file is checked by rank 0 in a streaming pass, then sent
/// in chunks to the ranks of the rows' id blocks (never held whole). Bad files throw
/// InputError on every rank with the serial reader's message (the first bad line or row in
/// file order, whichever rank found it). A packing is generated on all ranks together
/// (generate_packing_slice), each holding its share.
SpecimenSlice build_specimen_slice(MPI_Comm comm, const SpecimenSpec& spec);

/// Particles in the lattice (without generating it).
std::int64_t lattice_size(const LatticeSpec& spec);

/// The particle count a lattice has, computed in floating point (no overflow, no allocation).
double lattice_count_estimate(const LatticeSpec& spec);

/// Particle files are at most kParticleFileBaseBytes + kParticleFileBytesPerParticle times
/// spec.max_particles bytes (a CSV row of five %.17g numbers is about 120 bytes).
inline constexpr double kParticleFileBaseBytes = 65536;
inline constexpr double kParticleFileBytesPerParticle = 256;
double particle_file_byte_limit(const SpecimenSpec& spec);

/// InputError naming the file if spec.file is not a regular file (checked with stat, so a FIFO
/// never blocks) or is larger than particle_file_byte_limit(spec); called before any read.
void check_particle_file(const SpecimenSpec& spec);

/// InputError naming the key if the specimen asks for more than spec.max_particles particles
/// (lattice counts, packing count), or if `n_read` (a file's particles) exceeds it; a particle
/// file is first checked by check_particle_file.
void check_particle_limit(const SpecimenSpec& spec, double n_read = 0);

/// The specimen a scenario describes: a lattice, a packing (generate_packing; `progress` is
/// passed on) or a particle file (read_specimen_file: CSV, or HDF5 for .h5 / .hdf5).
SpecimenParticles build_specimen(const SpecimenSpec& spec,
                                 const PackingProgressCallback& progress = {});

}  // namespace ddem
