// A rank's block of a specimen (collective; kept out of specimen.cpp, which the MPI-free fuzz
// build of the readers compiles).
#include <algorithm>
#include <fstream>
#include <limits>

#include "ddem/parallel/collective.hpp"
#include "ddem/parallel/exchange.hpp"
#include "ddem/specimen/specimen.hpp"
#include "ddem/specimen/specimen_io.hpp"

namespace ddem {

namespace {

// The error of the lowest rank (or of the smallest key), thrown on every rank.
void throw_first(MPI_Comm comm, const std::string& error) {
  if (std::string first = first_error(comm, error); !first.empty()) throw InputError(first);
}

// HDF5: each rank reads its rows by hyperslab; row = id, so a rank's rows are its block.
SpecimenSlice hdf5_slice(MPI_Comm comm, const std::string& path) {
  SpecimenSlice slice;
  std::int64_t first = 0;
  std::string error;
  try {
    SpecimenFile f =
        read_specimen_hdf5_part(path, {rank_of(comm), size_of(comm)}, first, slice.n_global);
    slice.x = std::move(f.particles.x);
    slice.radius = std::move(f.particles.radius);
  } catch (const InputError& e) {
    error = e.what();  // every row before this rank's first bad one is good: the lowest rank's
  }                    // message is the serial reader's
  throw_first(comm, error);
  for (std::size_t i = 0; i < slice.x.size(); ++i)
    slice.id.push_back(first + static_cast<std::int64_t>(i));
  return slice;
}

// One CSV row on its way to the rank of its id's block.
struct CsvItem {
  Vec3 x;
  double radius;
  std::int64_t id;
  std::int64_t line;
};

constexpr std::size_t kCsvChunk = std::size_t{1} << 16;  // rows rank 0 holds at a time

// Rank 0 reads the file once more and sends every chunk of rows to their blocks (collective:
// the other ranks take part in each chunk's exchange until rank 0 says it is done). Returns
// this rank's rows; `error`/`line` the first out-of-range id rank 0 met.
std::vector<CsvItem> scatter_csv(MPI_Comm comm, const std::string& path, const IdBlocks& blocks,
                                 std::string& error, std::int64_t& line) {
  std::vector<CsvItem> mine, chunk;
  std::vector<int> dest;
  const auto send = [&](int more) {
    MPI_Bcast(&more, 1, MPI_INT, 0, comm);
    if (!more) return false;
    const std::vector<CsvItem> got = exchange(comm, chunk, dest);
    mine.insert(mine.end(), got.begin(), got.end());
    chunk.clear(), dest.clear();
    return true;
  };
  if (rank_of(comm) != 0) {
    while (send(0 /* ignored: rank 0's flag */)) {
    }
    return mine;
  }
  std::int64_t row = 0;
  try {
    std::ifstream in(path, std::ios::binary);
    parse_particle_csv_rows(in, path, [&](const CsvRow& r) {
      const std::int64_t id = r.id >= 0 ? r.id : row;
      ++row;
      if (id >= blocks.n) {
        if (error.empty()) {
          error = path + ":" + std::to_string(r.line) + ": id: expected a permutation of 0.." +
                  std::to_string(blocks.n - 1) + ", got id " + std::to_string(id) +
                  " (out of range)";
          line = r.line;
        }
        return;
      }
      chunk.push_back({r.x, r.radius, id, r.line});
      dest.push_back(blocks.rank_of(id));
      if (chunk.size() == kCsvChunk) send(1);
    });
  } catch (const InputError& e) {  // the file changed since the first pass
    if (error.empty()) {
      error = e.what();
      line = 0;
    }
  }
  send(1);
  send(0);
  return mine;
}

// CSV: rank 0 checks every row (first pass, nothing kept), then streams the rows in chunks to
// the ranks of their ids' blocks; each rank checks its ids for repeats.
SpecimenSlice csv_slice(MPI_Comm comm, const std::string& path) {
  std::int64_t n = 0;
  std::string error;
  if (rank_of(comm) == 0) {
    try {
      std::ifstream in(path, std::ios::binary);
      if (!in) throw InputError("cannot open particle file '" + path + "'");
      parse_particle_csv_rows(in, path, [&](const CsvRow&) { ++n; });
      if (in.bad()) throw InputError("cannot read particle file '" + path + "'");
    } catch (const InputError& e) {
      error = e.what();
    }
  }
  throw_first(comm, error);
  broadcast(comm, &n, 1, 0);
  const IdBlocks blocks{n, size_of(comm)};
  std::int64_t line = 0;
  std::vector<CsvItem> mine = scatter_csv(comm, path, blocks, error, line);
  std::sort(mine.begin(), mine.end(), [](const CsvItem& l, const CsvItem& r) {
    return l.id != r.id ? l.id < r.id : l.line < r.line;
  });
  for (std::size_t k = 1; k < mine.size(); ++k)
    if (mine[k].id == mine[k - 1].id && (error.empty() || mine[k].line < line)) {
      error = path + ":" + std::to_string(mine[k].line) + ": id: expected a permutation of 0.." +
              std::to_string(n - 1) + ", got id " + std::to_string(mine[k].id) + " (repeated)";
      line = mine[k].line;
    }
  if (std::string first = first_error(comm, error, line); !first.empty()) throw InputError(first);
  SpecimenSlice slice;
  slice.n_global = n;
  for (const CsvItem& c : mine) {
    slice.id.push_back(c.id);
    slice.x.push_back(c.x);
    slice.radius.push_back(c.radius);
  }
  return slice;
}

/// Collective: check_particle_extent on the slices, the reach measured in the smallest radius
/// of all of them; the message of the lowest particle id at fault, whichever rank holds it.
void check_slice_extent(MPI_Comm comm, const SpecimenSlice& slice, const std::string& path) {
  double smallest = std::numeric_limits<double>::infinity();
  for (double r : slice.radius) smallest = std::min(smallest, r);
  smallest = global_min(comm, smallest);
  const std::string error = particle_extent_error(slice.x, slice.radius, slice.id, smallest, path);
  std::int64_t key = std::numeric_limits<std::int64_t>::max();
  if (!error.empty() && !slice.id.empty()) key = slice.id.front();  // the slice's first id
  if (std::string first = first_error(comm, error, key); !first.empty()) throw InputError(first);
}

}  // namespace

SpecimenSlice build_specimen_slice(MPI_Comm comm, const SpecimenSpec& spec) {
  const int rank = rank_of(comm), size = size_of(comm);
  check_particle_limit(spec);  // before anything is allocated
  if (spec.lattice) {          // generated where it is needed: O(N / P) per rank
    const std::int64_t n = lattice_size(*spec.lattice);
    return generate_lattice_slice(*spec.lattice, n * rank / size, n * (rank + 1) / size,
                                  [&](Vec3& lo, Vec3& hi) {
                                    double box[6] = {-lo.x, -lo.y, -lo.z, hi.x, hi.y, hi.z};
                                    global_max_in_place(comm, box, 6);
                                    lo = {-box[0], -box[1], -box[2]};
                                    hi = {box[3], box[4], box[5]};
                                  });
  }
  if (!spec.packing) {  // a particle file, read by slices: O(N / P) per rank
    SpecimenSlice slice =
        is_hdf5_path(spec.file) ? hdf5_slice(comm, spec.file) : csv_slice(comm, spec.file);
    check_slice_extent(comm, slice, spec.file);
    return slice;
  }
  // A packing is generated on all ranks, each holding its share: O(N / P) per rank.
  SpecimenSlice slice = generate_packing_slice(comm, *spec.packing).particles;
  return slice;
}

}  // namespace ddem
