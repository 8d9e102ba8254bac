#include "ddem/io/checkpoint.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <numeric>
#include <stdexcept>
#include <string_view>
#include <system_error>

#include "ddem/io/scenario.hpp"
#include "ddem/parallel/collective.hpp"
#include "io/hdf5_io.hpp"

namespace ddem {

namespace fs = std::filesystem;

namespace {

constexpr const char* kFormat = "ddem checkpoint";
constexpr std::int64_t kVersion = 1;

static_assert(sizeof(Vec3) == 3 * sizeof(double) && sizeof(Sym3) == 6 * sizeof(double));
static_assert(sizeof(BondState) == 1);

// Flushes a closed file's data to stable storage before it gets its final name, so that a node
// crash right after the rename cannot leave a named but empty checkpoint.
std::string sync_file(const std::string& path) {
  const int fd = ::open(path.c_str(), O_RDONLY);
  if (fd < 0) return "cannot open '" + path + "' to sync it";
  const int status = ::fsync(fd);
  ::close(fd);
  return status == 0 ? std::string() : "cannot sync '" + path + "' to disk";
}

// How each field type of the particle table is stored: HDF5 types and columns per row.
template <class T>
struct Stored;
template <>
struct Stored<double> {
  static constexpr std::size_t cols = 1;
  static hid_t file_type() { return H5T_IEEE_F64LE; }
  static hid_t mem_type() { return H5T_NATIVE_DOUBLE; }
  static auto read(const h5::Reader& f, const char* name, std::size_t& rows) {
    return f.doubles(name, cols, rows);
  }
};
template <>
struct Stored<Vec3> : Stored<double> {
  static constexpr std::size_t cols = 3;
  static auto read(const h5::Reader& f, const char* name, std::size_t& rows) {
    return f.doubles(name, cols, rows);
  }
};
template <>
struct Stored<Sym3> : Stored<double> {
  static constexpr std::size_t cols = 6;
  static auto read(const h5::Reader& f, const char* name, std::size_t& rows) {
    return f.doubles(name, cols, rows);
  }
};
template <>
struct Stored<std::int64_t> {
  static constexpr std::size_t cols = 1;
  static hid_t file_type() { return H5T_STD_I64LE; }
  static hid_t mem_type() { return H5T_NATIVE_INT64; }
  static auto read(const h5::Reader& f, const char* name, std::size_t& rows) {
    return f.int64s(name, cols, rows);
  }
};
template <>
struct Stored<std::int32_t> {
  static constexpr std::size_t cols = 1;
  static hid_t file_type() { return H5T_STD_I32LE; }
  static hid_t mem_type() { return H5T_NATIVE_INT32; }
  static auto read(const h5::Reader& f, const char* name, std::size_t& rows) {
    return f.int32s(name, cols, rows);
  }
};
template <>
struct Stored<std::uint8_t> {
  static constexpr std::size_t cols = 1;
  static hid_t file_type() { return H5T_STD_U8LE; }
  static hid_t mem_type() { return H5T_NATIVE_UINT8; }
  static auto read(const h5::Reader& f, const char* name, std::size_t& rows) {
    return f.uint8s(name, cols, rows);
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

// Every field but the id, put in id order (row_of[id] is the id's row in the file).
void read_particles(const h5::Reader& f, const std::string& head,
                    const std::vector<std::size_t>& row_of, ParticleStore& p) {
  const std::size_t n = row_of.size();
  for_each_particle_field([&](const auto& row) {
    using T = typename std::decay_t<decltype(row)>::value_type;
    using S = Stored<T>;
    if (std::string_view(row.name) == "id") return;  // the permutation itself
    const std::string name = particle_dataset(row.name);
    std::size_t rows = 0;
    const auto stored = S::read(f, name.c_str(), rows);
    if (rows != n)
      throw InputError(head + ": dataset '" + name + "' has " + std::to_string(rows) +
                       " rows, expected " + std::to_string(n));
    auto& field = p.*row.data;
    for (std::size_t i = 0; i < n; ++i)
      std::memcpy(static_cast<void*>(&field[i]), &stored[S::cols * row_of[i]], sizeof(T));
  });
}

/// Collective: the root attributes (format, version, counters, times, energies, scheme) and
/// the scenario text, the header read_header checks before anything else is read.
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
/// one), then reads the header attributes and the scenario into `d` and checks them.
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
  d.scenario_yaml = f.text("scenario");
  if (d.step < 0 || d.n_particles <= 0 || !(d.dt > 0) || !(d.time >= 0))
    throw InputError(head + ": inconsistent header (step " + std::to_string(d.step) +
                     ", particles " + std::to_string(d.n_particles) + ", dt " +
                     std::to_string(d.dt) + ")");
}

/// Every dataset of a table must have its first dataset's rows: a short one is a damaged file.
void expect_rows(const std::string& head, const char* name, std::size_t got, std::size_t want) {
  if (got != want)
    throw InputError(head + ": dataset '" + name + "' has " + std::to_string(got) +
                     " rows, expected " + std::to_string(want));
}

/// The particle table (d.n_particles rows from the header), put in id order: the ids must be
/// a permutation of 0..n-1, and every radius and mass positive.
void read_particle_table(const h5::Reader& f, const std::string& head, CheckpointData& d) {
  const std::size_t n = static_cast<std::size_t>(d.n_particles);
  std::size_t rows = 0;
  const std::vector<std::int64_t> id = f.int64s("particles/id", 1, rows);
  expect_rows(head, "particles/id", rows, n);
  std::vector<std::size_t> row_of(n, n);
  for (std::size_t r = 0; r < n; ++r) {
    if (id[r] < 0 || id[r] >= d.n_particles || row_of[id[r]] != n)
      throw InputError(head + ": particle ids are not a permutation of 0.." +
                       std::to_string(n - 1) + " (row " + std::to_string(r) + ")");
    row_of[id[r]] = r;
  }
  ParticleStore& p = d.particles;
  p.resize(n);
  p.n_owned = n;
  for (std::size_t i = 0; i < n; ++i) p.gid[i] = static_cast<std::int64_t>(i);
  read_particles(f, head, row_of, p);
  for (std::size_t i = 0; i < n; ++i)
    if (!(p.radius[i] > 0) || !(p.mass[i] > 0))
      throw InputError(head + ": particle " + std::to_string(i) +
                       " has a non-positive radius or mass");
}

/// Contact histories, checked against the particle count and sorted by key (the writers'
/// rank order is not the reader's).
std::vector<ContactRecord> read_contacts(const h5::Reader& f, const std::string& head,
                                         std::int64_t n_particles) {
  std::size_t rows = 0;
  const auto ids = f.int64s("contacts/ids", 2, rows);
  const std::size_t nc = rows;
  const auto state = f.uint8s("contacts/state", 1, rows);
  expect_rows(head, "contacts/state", rows, nc);
  const auto d0 = f.doubles("contacts/d0", 1, rows);
  expect_rows(head, "contacts/d0", rows, nc);
  const auto fte = f.doubles("contacts/f_te", 3, rows);
  expect_rows(head, "contacts/f_te", rows, nc);
  std::vector<ContactRecord> contacts(nc);
  for (std::size_t k = 0; k < nc; ++k) {
    const std::int64_t a = ids[2 * k], b = ids[2 * k + 1];
    if (a < 0 || b >= n_particles || a >= b || state[k] > 2)
      throw InputError(head + ": contact row " + std::to_string(k) + " is inconsistent (ids " +
                       std::to_string(a) + ", " + std::to_string(b) + ", state " +
                       std::to_string(state[k]) + ")");
    contacts[k] = {a,
                   b,
                   static_cast<BondState>(state[k]),
                   d0[k],
                   {fte[3 * k], fte[3 * k + 1], fte[3 * k + 2]}};
  }
  std::sort(contacts.begin(), contacts.end(), [](const ContactRecord& l, const ContactRecord& r) {
    return l.gid_a != r.gid_a ? l.gid_a < r.gid_a : l.gid_b < r.gid_b;
  });
  return contacts;
}

/// Tangential wall springs, checked against the particle count (kept in file order).
std::vector<WallSpringRecord> read_wall_springs(const h5::Reader& f, const std::string& head,
                                                std::int64_t n_particles) {
  std::size_t rows = 0;
  const auto wall = f.int32s("wall_springs/wall", 1, rows);
  const std::size_t ns = rows;
  const auto wid = f.int64s("wall_springs/id", 1, rows);
  expect_rows(head, "wall_springs/id", rows, ns);
  const auto spring = f.doubles("wall_springs/spring", 3, rows);
  expect_rows(head, "wall_springs/spring", rows, ns);
  std::vector<WallSpringRecord> springs(ns);
  for (std::size_t k = 0; k < ns; ++k) {
    if (wall[k] < 0 || wid[k] < 0 || wid[k] >= n_particles)
      throw InputError(head + ": wall spring row " + std::to_string(k) + " is inconsistent");
    springs[k] = {wall[k], wid[k], {spring[3 * k], spring[3 * k + 1], spring[3 * k + 2]}};
  }
  return springs;
}

}  // namespace

void write_checkpoint(MPI_Comm comm, const std::string& path, const CheckpointData& d) {
  int rank = 0, size = 1;
  MPI_Comm_rank(comm, &rank);
  MPI_Comm_size(comm, &size);
  const std::string tmp = path + ".tmp";

  std::string error;
  try {
    h5::QuietErrors quiet;
    h5::ParallelWriter f(comm, tmp, "checkpoint");
    write_header(f, d, size);
    write_particles(f, d.particles);
    write_contacts(f, d.contacts);
    write_wall_springs(f, d.wall_springs);
    f.close();
  } catch (const std::exception& e) {
    error = e.what();  // the same on every rank: the calls above are collective
  }
  if (!error.empty()) {
    if (rank == 0) {
      std::error_code ec;
      fs::remove(tmp, ec);
    }
    throw std::runtime_error(error);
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
  }
  error = broadcast_error(comm, std::move(error));
  if (!error.empty()) throw std::runtime_error(error);
}

CheckpointData read_checkpoint(const std::string& path) {
  const std::string head = "checkpoint " + path;
  h5::QuietErrors quiet;
  CheckpointData d;
  try {
    h5::Reader f(path);
    read_header(f, head, d);
    read_particle_table(f, head, d);
    d.contacts = read_contacts(f, head, d.n_particles);
    d.wall_springs = read_wall_springs(f, head, d.n_particles);
  } catch (const InputError&) {
    throw;
  } catch (const std::exception& e) {
    // The HDF5 reader's messages start with the quoted path.
    throw InputError("checkpoint " + std::string(e.what()));
  }
  return d;
}

}  // namespace ddem
