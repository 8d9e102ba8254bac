#include "ddem/io/checkpoint.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <numeric>
#include <stdexcept>
#include <string_view>
#include <system_error>
#include <type_traits>

#include "ddem/io/scenario.hpp"
#include "ddem/parallel/collective.hpp"
#include "ddem/parallel/exchange.hpp"
#include "ddem/parallel/migration.hpp"
#include "io/hdf5_io.hpp"

namespace ddem {

namespace fs = std::filesystem;

namespace {

constexpr const char* kFormat = "ddem checkpoint";
constexpr std::int64_t kVersion = 2;  // 2: checksums

static_assert(sizeof(Vec3) == 3 * sizeof(double) && sizeof(Sym3) == 6 * sizeof(double));
static_assert(sizeof(BondState) == 1);

// Flushes a closed file's data to stable storage before it gets its final name, so that a node
// crash right after the rename cannot leave a named but empty checkpoint.
std::string sync_file(const std::string& path) {
  const int fd = ::open(path.c_str(), O_RDONLY);
  if (fd < 0) return "cannot open '" + path + "' to sync it: " + std::strerror(errno);
  const int status = ::fsync(fd);
  const int err = errno;
  ::close(fd);
  return status == 0 ? std::string() : "cannot sync '" + path + "' to disk: " + std::strerror(err);
}

// How each field type of the particle table is stored: HDF5 types, columns per row, and how
// a slice of its rows is read.
template <class T>
struct Stored;
template <>
struct Stored<double> {
  static constexpr std::size_t cols = 1;
  static hid_t file_type() { return H5T_IEEE_F64LE; }
  static hid_t mem_type() { return H5T_NATIVE_DOUBLE; }
  static auto read(const h5::Reader& f, const char* name, std::size_t c, h5::Part part,
                   h5::Rows& rows) {
    return f.doubles(name, c, part, rows);
  }
};
template <>
struct Stored<Vec3> : Stored<double> {
  static constexpr std::size_t cols = 3;
};
template <>
struct Stored<Sym3> : Stored<double> {
  static constexpr std::size_t cols = 6;
};
template <>
struct Stored<std::int64_t> {
  static constexpr std::size_t cols = 1;
  static hid_t file_type() { return H5T_STD_I64LE; }
  static hid_t mem_type() { return H5T_NATIVE_INT64; }
  static auto read(const h5::Reader& f, const char* name, std::size_t c, h5::Part part,
                   h5::Rows& rows) {
    return f.int64s(name, c, part, rows);
  }
};
template <>
struct Stored<std::int32_t> {
  static constexpr std::size_t cols = 1;
  static hid_t file_type() { return H5T_STD_I32LE; }
  static hid_t mem_type() { return H5T_NATIVE_INT32; }
  static auto read(const h5::Reader& f, const char* name, std::size_t c, h5::Part part,
                   h5::Rows& rows) {
    return f.int32s(name, c, part, rows);
  }
};
template <>
struct Stored<std::uint8_t> {
  static constexpr std::size_t cols = 1;
  static hid_t file_type() { return H5T_STD_U8LE; }
  static hid_t mem_type() { return H5T_NATIVE_UINT8; }
  static auto read(const h5::Reader& f, const char* name, std::size_t c, h5::Part part,
                   h5::Rows& rows) {
    return f.uint8s(name, c, part, rows);
  }
};

std::string particle_dataset(const char* field) { return std::string("particles/") + field; }

// Every field of the particle table as particles/<name>, n rows of this rank.
void write_particles(h5::ParallelWriter& f, const ParticleStore& p) {
  for_each_particle_field([&](const auto& row) {
    using S = Stored<typename std::decay_t<decltype(row)>::value_type>;
    f.dataset(particle_dataset(row.name).c_str(), S::file_type(), S::mem_type(), S::cols, p.n_owned,
              (p.*row.data).data());
  });
}

/// The checksum of the root attributes that describe the state (header_checksum).
std::uint64_t header_checksum(const std::int64_t (&ints)[6], const double (&reals)[6],
                              const std::string& scheme, const std::string& run_id) {
  const std::uint64_t rows = h5::rows_checksum(0, ints, 1, sizeof ints) ^
                             h5::rows_checksum(1, reals, 1, sizeof reals) ^
                             h5::rows_checksum(2, scheme.data(), 1, scheme.size()) ^
                             h5::rows_checksum(3, run_id.data(), 1, run_id.size());
  return h5::finish_checksum(rows, 4);
}

/// Collective: the root attributes (format, version, counters, times, energies, scheme, their
/// checksum) and the scenario text, the header read_header checks before anything else.
void write_header(h5::ParallelWriter& f, const CheckpointData& d, int size) {
  f.string_attribute("format", kFormat);
  const std::int64_t ints[] = {kVersion, d.step, d.n_particles, size, d.bonds_broken, d.rebuilds};
  const char* int_names[] = {"version", "step", "n_particles", "ranks", "bonds_broken", "rebuilds"};
  for (int k = 0; k < 6; ++k)
    f.scalar_attribute(int_names[k], H5T_STD_I64LE, H5T_NATIVE_INT64, &ints[k]);
  const double reals[] = {d.time,           d.dt,           d.dt_critical,
                          d.energy_initial, d.energy_input, d.max_energy_ratio};
  const char* real_names[] = {"time",           "dt",           "dt_critical",
                              "energy_initial", "energy_input", "max_energy_ratio"};
  for (int k = 0; k < 6; ++k)
    f.scalar_attribute(real_names[k], H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, &reals[k]);
  f.string_attribute("scheme", d.scheme);
  f.string_attribute("run_id", d.run_id);
  const std::uint64_t sum = header_checksum(ints, reals, d.scheme, d.run_id);
  f.scalar_attribute("header_checksum", H5T_STD_U64LE, H5T_NATIVE_UINT64, &sum);
  f.text_dataset("scenario", d.scenario_yaml);
}

/// Collective: this rank's contact histories as contacts/{ids, state, d0, f_te} columns.
void write_contacts(h5::ParallelWriter& f, const std::vector<ContactRecord>& contacts) {
  const std::size_t nc = contacts.size();
  std::vector<std::int64_t> ids(2 * nc);
  std::vector<std::uint8_t> state(nc);
  std::vector<double> d0(nc), fte(3 * nc);
  for (std::size_t k = 0; k < nc; ++k) {
    const ContactRecord& c = contacts[k];
    ids[2 * k] = c.gid_a;
    ids[2 * k + 1] = c.gid_b;
    state[k] = static_cast<std::uint8_t>(c.state);
    d0[k] = c.d0;
    fte[3 * k] = c.f_te.x, fte[3 * k + 1] = c.f_te.y, fte[3 * k + 2] = c.f_te.z;
  }
  f.dataset("contacts/ids", H5T_STD_I64LE, H5T_NATIVE_INT64, 2, nc, ids.data());
  f.dataset("contacts/state", H5T_STD_U8LE, H5T_NATIVE_UINT8, 1, nc, state.data());
  f.dataset("contacts/d0", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, 1, nc, d0.data());
  f.dataset("contacts/f_te", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, 3, nc, fte.data());
}

/// Collective: this rank's tangential wall springs as wall_springs/{wall, id, spring} columns.
void write_wall_springs(h5::ParallelWriter& f, const std::vector<WallSpringRecord>& springs) {
  const std::size_t ns = springs.size();
  std::vector<std::int32_t> wall(ns);
  std::vector<std::int64_t> wid(ns);
  std::vector<double> spring(3 * ns);
  for (std::size_t k = 0; k < ns; ++k) {
    const WallSpringRecord& s = springs[k];
    wall[k] = s.wall;
    wid[k] = s.gid;
    spring[3 * k] = s.spring.x, spring[3 * k + 1] = s.spring.y, spring[3 * k + 2] = s.spring.z;
  }
  f.dataset("wall_springs/wall", H5T_STD_I32LE, H5T_NATIVE_INT32, 1, ns, wall.data());
  f.dataset("wall_springs/id", H5T_STD_I64LE, H5T_NATIVE_INT64, 1, ns, wid.data());
  f.dataset("wall_springs/spring", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, 3, ns, spring.data());
}

/// Checks the format and version first (another program's file is told apart from a damaged
/// one), then reads the header attributes and the scenario into `d` and checks them and their
/// checksums.
void read_header(const h5::Reader& f, const std::string& head, CheckpointData& d) {
  if (!f.has_attribute("format") || f.string_attribute("format") != kFormat)
    throw InputError(head + ": not a ddem checkpoint (no attribute format = '" +
                     std::string(kFormat) + "'; a snapshot or another program's file?)");
  const std::int64_t version = f.int64_attribute("version");
  if (version != kVersion)
    throw InputError(head + ": checkpoint format version " + std::to_string(version) +
                     ", this ddem reads version " + std::to_string(kVersion));
  d.step = f.int64_attribute("step");
  d.n_particles = f.int64_attribute("n_particles");
  d.bonds_broken = f.int64_attribute("bonds_broken");
  d.rebuilds = f.int64_attribute("rebuilds");
  d.ranks = f.int64_attribute("ranks");
  d.time = f.double_attribute("time");
  d.dt = f.double_attribute("dt");
  d.dt_critical = f.double_attribute("dt_critical");
  d.energy_initial = f.double_attribute("energy_initial");
  d.energy_input = f.double_attribute("energy_input");
  d.max_energy_ratio = f.double_attribute("max_energy_ratio");
  d.scheme = f.string_attribute("scheme");
  if (f.has_attribute("run_id")) d.run_id = f.string_attribute("run_id");
  const std::int64_t ints[] = {version, d.step, d.n_particles, d.ranks, d.bonds_broken, d.rebuilds};
  const double reals[] = {d.time,           d.dt,           d.dt_critical,
                          d.energy_initial, d.energy_input, d.max_energy_ratio};
  if (f.uint64_attribute("header_checksum") != header_checksum(ints, reals, d.scheme, d.run_id))
    throw InputError(
        head +
        ": the root attributes (step, time, dt, counters, energies, scheme, run id) fail "
        "their checksum 'header_checksum': the file is damaged or was edited");
  d.scenario_yaml = f.text("scenario");
  const std::size_t bytes = d.scenario_yaml.size();
  if (f.checksum_of("scenario") !=
      h5::finish_checksum(h5::rows_checksum(0, d.scenario_yaml.data(), bytes, 1), bytes))
    throw InputError(head +
                     ": dataset 'scenario' fails its checksum: the stored scenario is damaged "
                     "or was edited");
  if (d.step < 0 || d.n_particles <= 0 || !(d.dt > 0) || !(d.time >= 0))
    throw InputError(head + ": inconsistent header (step " + std::to_string(d.step) +
                     ", particles " + std::to_string(d.n_particles) + ", dt " +
                     std::to_string(d.dt) + ")");
}

/// One dataset's checksum: the stored value and this rank's part of the computed one.
struct Check {
  std::string dataset;
  std::uint64_t stored = 0, local = 0, rows = 0;
};

/// This rank's rows of the tables, as read (file order), before any check of their contents.
struct RawSlice {
  ParticleStore p;  ///< rows [first_row, first_row + p.size()) of particles/*
  std::size_t first_row = 0;
  std::vector<ContactRecord> contacts;
  std::size_t contact_row = 0;
  std::vector<WallSpringRecord> springs;
  std::size_t spring_row = 0;
};

/// Reads this rank's part of datasets and notes their checksums.
struct SliceReader {
  const h5::Reader& f;
  const std::string& head;
  h5::Part part;
  std::vector<Check> checks;

  template <class E>
  std::vector<E> read(const std::string& name, std::size_t cols, h5::Rows& rows) {
    std::vector<E> v = Stored<E>::read(f, name.c_str(), cols, part, rows);
    checks.push_back({name, f.checksum_of(name.c_str()),
                      h5::rows_checksum(rows.begin, v.data(), rows.size(), cols * sizeof(E)),
                      rows.total});
    return v;
  }
  /// Every dataset of a table must have its first dataset's rows: a short one is damage.
  void expect_rows(const std::string& name, std::size_t got, std::size_t want) const {
    if (got != want)
      throw InputError(head + ": dataset '" + name + "' has " + std::to_string(got) +
                       " rows, expected " + std::to_string(want));
  }
};

template <class T>
using Element = std::conditional_t<std::is_same_v<T, Vec3> || std::is_same_v<T, Sym3>, double, T>;

/// This rank's rows of every particles/<field> dataset (n rows each).
void read_particle_rows(SliceReader& s, std::size_t n, RawSlice& raw) {
  ParticleStore& p = raw.p;
  bool first = true;
  for_each_particle_field([&](const auto& row) {
    using T = typename std::decay_t<decltype(row)>::value_type;
    using E = Element<T>;
    const std::string name = particle_dataset(row.name);
    h5::Rows rows;
    const std::vector<E> v = s.read<E>(name, Stored<T>::cols, rows);
    s.expect_rows(name, rows.total, n);
    if (first) p.resize(rows.size()), raw.first_row = rows.begin, first = false;
    if (!v.empty())
      std::memcpy(static_cast<void*>((p.*row.data).data()), v.data(), sizeof(E) * v.size());
  });
  p.n_owned = p.size();
}

/// This rank's rows of contacts/{ids, state, d0, f_te} (not yet checked).
void read_contact_rows(SliceReader& s, RawSlice& raw) {
  h5::Rows rows;
  const auto ids = s.read<std::int64_t>("contacts/ids", 2, rows);
  const std::size_t nc = rows.total;
  raw.contact_row = rows.begin;
  const auto state = s.read<std::uint8_t>("contacts/state", 1, rows);
  s.expect_rows("contacts/state", rows.total, nc);
  const auto d0 = s.read<double>("contacts/d0", 1, rows);
  s.expect_rows("contacts/d0", rows.total, nc);
  const auto fte = s.read<double>("contacts/f_te", 3, rows);
  s.expect_rows("contacts/f_te", rows.total, nc);
  raw.contacts.resize(rows.size());
  for (std::size_t k = 0; k < rows.size(); ++k)
    raw.contacts[k] = {ids[2 * k],
                       ids[2 * k + 1],
                       static_cast<BondState>(state[k]),
                       d0[k],
                       {fte[3 * k], fte[3 * k + 1], fte[3 * k + 2]}};
}

/// This rank's rows of wall_springs/{wall, id, spring} (not yet checked).
void read_spring_rows(SliceReader& s, RawSlice& raw) {
  h5::Rows rows;
  const auto wall = s.read<std::int32_t>("wall_springs/wall", 1, rows);
  const std::size_t ns = rows.total;
  raw.spring_row = rows.begin;
  const auto wid = s.read<std::int64_t>("wall_springs/id", 1, rows);
  s.expect_rows("wall_springs/id", rows.total, ns);
  const auto spring = s.read<double>("wall_springs/spring", 3, rows);
  s.expect_rows("wall_springs/spring", rows.total, ns);
  raw.springs.resize(rows.size());
  for (std::size_t k = 0; k < rows.size(); ++k)
    raw.springs[k] = {wall[k], wid[k], {spring[3 * k], spring[3 * k + 1], spring[3 * k + 2]}};
}

/// Collective: the first dataset whose checksum over all ranks' rows differs from the stored
/// one (the same answer on every rank), or "".
std::string checksum_error(MPI_Comm comm, const std::string& head, const std::vector<Check>& c) {
  std::vector<std::uint64_t> sums(c.size());
  for (std::size_t k = 0; k < c.size(); ++k) sums[k] = c[k].local;
  if (!sums.empty())
    MPI_Allreduce(MPI_IN_PLACE, sums.data(), static_cast<int>(sums.size()), MPI_UINT64_T, MPI_BXOR,
                  comm);
  for (std::size_t k = 0; k < c.size(); ++k)
    if (h5::finish_checksum(sums[k], c[k].rows) != c[k].stored)
      return head + ": dataset '" + c[k].dataset +
             "' fails its checksum: the file is damaged or was edited";
  return {};
}

/// The first non-finite value of this rank's rows of a floating-point particle field, or "".
template <class T>
std::string non_finite(const std::string& head, const char* field, const std::vector<T>& v,
                       std::size_t first_row) {
  if constexpr (std::is_same_v<Element<T>, double>) {
    constexpr std::size_t cols = sizeof(T) / sizeof(double);
    for (std::size_t i = 0; i < v.size(); ++i) {
      double x[cols];
      std::memcpy(x, &v[i], sizeof x);
      for (double c : x)
        if (!std::isfinite(c))
          return head + ": dataset '" + particle_dataset(field) + "' row " +
                 std::to_string(first_row + i) +
                 " holds a non-finite value (NaN or infinity): the file is damaged";
    }
  }
  return {};
}

/// This rank's first inconsistent row, or "": particle ids out of range, a non-positive
/// radius or mass, non-finite values, contacts or wall springs naming no particle.
std::string row_error(const std::string& head, std::int64_t n, const RawSlice& raw) {
  const ParticleStore& p = raw.p;
  for (std::size_t i = 0; i < p.size(); ++i) {
    const std::string row = std::to_string(raw.first_row + i);
    if (p.gid[i] < 0 || p.gid[i] >= n)
      return head + ": particle ids are not a permutation of 0.." + std::to_string(n - 1) +
             " (row " + row + " holds id " + std::to_string(p.gid[i]) + ")";
    if (!(p.radius[i] > 0) || !(p.mass[i] > 0))
      return head + ": particle " + std::to_string(p.gid[i]) + " (row " + row +
             ") has a non-positive radius or mass";
  }
  std::string error;
  for_each_particle_field([&](const auto& f) {
    if (error.empty()) error = non_finite(head, f.name, p.*f.data, raw.first_row);
  });
  if (!error.empty()) return error;
  for (std::size_t k = 0; k < raw.contacts.size(); ++k) {
    const ContactRecord& c = raw.contacts[k];
    const auto state = static_cast<unsigned>(c.state);
    if (c.gid_a < 0 || c.gid_b >= n || c.gid_a >= c.gid_b || state > 2)
      return head + ": contact row " + std::to_string(raw.contact_row + k) +
             " is inconsistent (ids " + std::to_string(c.gid_a) + ", " + std::to_string(c.gid_b) +
             ", state " + std::to_string(state) + ")";
  }
  for (std::size_t k = 0; k < raw.springs.size(); ++k) {
    const WallSpringRecord& s = raw.springs[k];
    if (s.wall < 0 || s.gid < 0 || s.gid >= n)
      return head + ": wall spring row " + std::to_string(raw.spring_row + k) + " is inconsistent";
  }
  return {};
}

/// Collective: ids that appear twice (each id's block rank sees all its rows), or "". With
/// every id in range and n rows in all, no repeat means a permutation.
std::string permutation_error(MPI_Comm comm, const std::string& head, const IdBlocks& blocks,
                              const RawSlice& raw) {
  struct IdRow {
    std::int64_t id, row;
  };
  std::vector<IdRow> mine(raw.p.size());
  std::vector<int> dest(raw.p.size());
  for (std::size_t i = 0; i < raw.p.size(); ++i) {
    mine[i] = {raw.p.gid[i], static_cast<std::int64_t>(raw.first_row + i)};
    dest[i] = blocks.rank_of(raw.p.gid[i]);
  }
  std::vector<IdRow> got = exchange(comm, mine, dest);
  std::sort(got.begin(), got.end(), [](const IdRow& l, const IdRow& r) {
    return l.id != r.id ? l.id < r.id : l.row < r.row;
  });
  for (std::size_t k = 1; k < got.size(); ++k)
    if (got[k].id == got[k - 1].id)
      return head + ": particle ids are not a permutation of 0.." + std::to_string(blocks.n - 1) +
             " (row " + std::to_string(got[k].row) + " repeats id " + std::to_string(got[k].id) +
             " of row " + std::to_string(got[k - 1].row) + ")";
  return {};
}

/// Collective: every particle to its id's block rank, every contact to the block ranks of its
/// ends, every wall spring to its particle's; the result in `d`.
void to_blocks(MPI_Comm comm, const IdBlocks& blocks, RawSlice& raw, CheckpointData& d) {
  ParticleStore& p = raw.p;
  std::vector<std::size_t> order(p.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::sort(order.begin(), order.end(),
            [&](std::size_t l, std::size_t r) { return p.gid[l] < p.gid[r]; });
  p.select(order);
  p.n_owned = p.size();
  std::vector<int> dest(p.size());
  for (std::size_t i = 0; i < p.size(); ++i) dest[i] = blocks.rank_of(p.gid[i]);
  migrate_particles(comm, p, dest);
  d.particles = std::move(p);
  d.first_id = blocks.begin(rank_of(comm));

  std::vector<ContactRecord> contacts;
  dest.clear();
  for (const ContactRecord& c : raw.contacts) {
    const int ra = blocks.rank_of(c.gid_a), rb = blocks.rank_of(c.gid_b);
    contacts.push_back(c), dest.push_back(ra);
    if (rb != ra) contacts.push_back(c), dest.push_back(rb);
  }
  d.contacts = exchange(comm, contacts, dest);
  std::sort(d.contacts.begin(), d.contacts.end(),
            [](const ContactRecord& l, const ContactRecord& r) {
              return l.gid_a != r.gid_a ? l.gid_a < r.gid_a : l.gid_b < r.gid_b;
            });
  dest.clear();
  for (const WallSpringRecord& s : raw.springs) dest.push_back(blocks.rank_of(s.gid));
  d.wall_springs = exchange(comm, raw.springs, dest);
}

/// Collective: `error` of the lowest rank that has one, thrown on every rank.
void throw_first(MPI_Comm comm, const std::string& error) {
  if (std::string first = first_error(comm, error); !first.empty()) throw InputError(first);
}
}  // namespace

void write_checkpoint(MPI_Comm comm, const std::string& path, const CheckpointData& d,
                      const Provenance* provenance) {
  int rank = 0, size = 1;
  MPI_Comm_rank(comm, &rank);
  MPI_Comm_size(comm, &size);
  const std::string tmp = path + ".tmp";

  std::string error;
  try {
    h5::QuietErrors quiet;
    h5::ParallelWriter f(comm, tmp, "checkpoint");
    f.enable_checksums();
    write_header(f, d, size);
    write_particles(f, d.particles);
    write_contacts(f, d.contacts);
    write_wall_springs(f, d.wall_springs);
    if (provenance) f.provenance(*provenance);
    f.close();
    f.verify_read_back();  // before it may replace the previous checkpoint
  } catch (const std::exception& e) {
    error = e.what();  // the same on every rank: the calls above are collective
  }
  if (!error.empty()) {  // every rank: the failures of ParallelWriter are agreed on
    if (rank == 0) {
      std::error_code ec;
      fs::remove(tmp, ec);  // the previous checkpoint stays as it was
    }
    throw OutputError(error);
  }

  // Every rank has closed the file; rank 0 makes it durable and gives it its name.
  MPI_Barrier(comm);
  if (rank == 0) {
    error = sync_file(tmp);
    if (error.empty()) {
      std::error_code ec;
      fs::rename(tmp, path, ec);
      if (ec) error = "cannot rename checkpoint '" + tmp + "' to '" + path + "': " + ec.message();
    }
    std::error_code ec;
    if (!error.empty()) fs::remove(tmp, ec);
  }
  error = broadcast_error(comm, std::move(error));
  if (!error.empty()) throw OutputError(error);
}

CheckpointData read_checkpoint_slice(MPI_Comm comm, const std::string& path) {
  const std::string head = "checkpoint " + path;
  CheckpointData d;
  RawSlice raw;
  std::vector<Check> checks;
  std::string error;
  {
    h5::QuietErrors quiet;
    try {
      h5::Reader f(path);
      read_header(f, head, d);
      SliceReader s{
          f,
          head,
          {static_cast<std::size_t>(rank_of(comm)), static_cast<std::size_t>(size_of(comm))},
          {}};
      read_particle_rows(s, static_cast<std::size_t>(d.n_particles), raw);
      read_contact_rows(s, raw);
      read_spring_rows(s, raw);
      checks = std::move(s.checks);
    } catch (const InputError& e) {
      error = e.what();
    } catch (const std::exception& e) {
      // The HDF5 reader's messages start with the quoted path.
      error = "checkpoint " + std::string(e.what());
    }
  }
  throw_first(comm, error);
  throw_first(comm, checksum_error(comm, head, checks));
  throw_first(comm, row_error(head, d.n_particles, raw));
  const IdBlocks blocks{d.n_particles, size_of(comm)};
  throw_first(comm, permutation_error(comm, head, blocks, raw));
  to_blocks(comm, blocks, raw, d);
  return d;
}

CheckpointData read_checkpoint(const std::string& path) {
  return read_checkpoint_slice(MPI_COMM_SELF, path);
}

}  // namespace ddem
