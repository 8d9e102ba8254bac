#pragma once
// Specimen files: CSV (x,y,z,radius) and HDF5 (datasets `position`, `radius`, optional `bonds`).
// The whole-specimen functions are serial (call from one rank to write, from any number of
// ranks to read); write_specimen_file(comm, ...) writes a distributed specimen in parallel.
#include <mpi.h>

#include <array>
#include <cstdint>
#include <functional>
#include <istream>
#include <string>
#include <utility>
#include <vector>

#include "ddem/io/provenance.hpp"
#include "ddem/specimen/specimen_particles.hpp"

namespace ddem {

/// A specimen file's content: particles (ids = row order) and optional bonds (pairs of ids).
struct SpecimenFile {
  SpecimenParticles particles;
  std::vector<std::array<std::int64_t, 2>> bonds;
};

/// True if `path` ends in .h5 or .hdf5 (any case): the HDF5 format; anything else is CSV.
bool is_hdf5_path(const std::string& path);

/// The header line of a written particle CSV file.
inline constexpr const char* kParticleCsvHeader = "x,y,z,radius\n";
/// One row `x,y,z,radius\n` of a written particle CSV file into `row` (every number with %.17g:
/// reads back bit for bit with read_particle_csv); returns its length.
int format_particle_csv_row(char (&row)[128], const Vec3& x, double radius);

/// Writes the header `x,y,z,radius` and one row per particle, every number with %.17g (reads
/// back bit for bit with read_particle_csv). Throws InputError if the file cannot be written.
void write_particle_csv(const std::string& path, const SpecimenParticles& s);

/// Writes an HDF5 file with datasets `position` (N x 3, 64-bit float, m), `radius` (N, m) and,
/// if `bonds` is not empty, `bonds` (M x 2, 64-bit integer particle ids). Replaces an existing
/// file. `provenance`, if given, becomes the root attributes provenance_* (provenance.hpp).
/// Throws InputError if the file cannot be written.
void write_specimen_hdf5(const std::string& path, const SpecimenParticles& s,
                         const std::vector<std::array<std::int64_t, 2>>& bonds = {},
                         const Provenance* provenance = nullptr);

/// Reads an HDF5 specimen: `position` (N x 3 floating point) or the three datasets `x`, `y`, `z`
/// (N each), `radius` (N, every value finite and > 0) and optionally `bonds` (M x 2 integers,
/// ids in [0, N), no self bonds). Throws InputError naming the file and the dataset for a
/// missing dataset, a wrong shape or type or a bad value, and for a file that is missing or is
/// not HDF5. HDF5's own error printing is off during the call.
SpecimenFile read_specimen_hdf5(const std::string& path);

/// A reader's share of a file's rows: [n index / count, n (index + 1) / count) of its n.
struct FilePart {
  long long index = 0, count = 1;
  std::pair<long long, long long> rows(long long n) const {
    return {n * index / count, n * (index + 1) / count};
  }
};

/// read_specimen_hdf5 for the rows of `part` only (hyperslabs of every dataset; the bonds are
/// split by their own rows): the same checks and messages, rows numbered as in the file.
/// `first_row` returns the part's first particle row, `n_total` the file's particle count.
SpecimenFile read_specimen_hdf5_part(const std::string& path, FilePart part,
                                     std::int64_t& first_row, std::int64_t& n_total);

/// read_specimen_hdf5 for .h5 / .hdf5 paths (bonds dropped), read_particle_csv otherwise.
SpecimenParticles read_specimen_file(const std::string& path);

/// InputError naming `path` and the particle for a radius outside [1e-30, 1e30] m or a particle
/// farther than 1e9 smallest radii from the origin (docs/scenario.md, "Limits"): what a run and
/// `ddem stats` accept of a particle file.
void check_particle_extent(const SpecimenParticles& particles, const std::string& path);
/// The message check_particle_extent would throw for the first particle at fault, measuring the
/// reach in `smallest_radius` (of the whole specimen, for a slice), naming particles by `ids`
/// (empty: by index); "" if none is.
std::string particle_extent_error(const std::vector<Vec3>& x, const std::vector<double>& radius,
                                  const std::vector<std::int64_t>& ids, double smallest_radius,
                                  const std::string& path);

/// write_specimen_hdf5 (with `provenance`) for .h5 / .hdf5 paths, write_particle_csv otherwise.
void write_specimen_file(const std::string& path, const SpecimenParticles& s,
                         const Provenance* provenance = nullptr);

/// Collective over comm: writes a specimen spread over the ranks, the slices stacked in rank
/// order, in the format write_specimen_file gives a whole one. HDF5: one parallel write, each
/// rank its rows (hyperslabs). CSV: rank 0 writes, receiving the other ranks' rows one rank at a
/// time (no rank holds more than its own slice and one other's text). A failure (a full disk,
/// say) throws OutputError on every rank with the same message.
void write_specimen_file(MPI_Comm comm, const std::string& path, const SpecimenSlice& s,
                         const Provenance* provenance);

/// Reads `x,y,z,radius[,id]` rows (m). A first line that does not parse as numbers is a header;
/// blank lines and lines starting with '#' are skipped. If ids are given they must be a
/// permutation of 0..N-1 and the particles are returned in id order. Throws InputError with
/// file and line for malformed rows, non-positive radii, or bad ids.
SpecimenParticles read_particle_csv(const std::string& path);

/// The same rules on text already in memory; `name` stands for the file in messages.
SpecimenParticles parse_particle_csv(const std::string& text, const std::string& name);

/// One data row of a particle CSV file.
struct CsvRow {
  Vec3 x;             ///< m
  double radius = 0;  ///< m
  long long id = -1;  ///< the id column, -1 if the file has none
  int line = 0;       ///< 1-based line in the file
};

/// The row checks of read_particle_csv (all but the id permutation, which needs all rows),
/// streaming: `row` is called for each data row in file order; nothing is kept. Throws
/// InputError with file and line as read_particle_csv does.
void parse_particle_csv_rows(std::istream& in, const std::string& name,
                             const std::function<void(const CsvRow&)>& row);

}  // namespace ddem
