// Specimen files (include/ddem/specimen/specimen_io.hpp): CSV writer, HDF5 reader and writer.
#include "ddem/specimen/specimen_io.hpp"

#include <hdf5.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <limits>
#include <utility>

#include "ddem/io/scenario.hpp"
#include "ddem/specimen/specimen.hpp"

namespace ddem {

namespace {

// One HDF5 identifier, closed with its own close function when the holder goes.
class Hid {
 public:
  using Close = herr_t (*)(hid_t);
  Hid(hid_t id, Close close) : id_(id), close_(close) {}
  Hid(const Hid&) = delete;
  Hid& operator=(const Hid&) = delete;
  ~Hid() {
    if (id_ >= 0) close_(id_);
  }
  hid_t get() const { return id_; }
  bool valid() const { return id_ >= 0; }

 private:
  hid_t id_;
  Close close_;
};

// HDF5's automatic error printing off while alive; the previous handler comes back afterwards.
class SilenceHdf5 {
 public:
  SilenceHdf5() {
    H5Eget_auto2(H5E_DEFAULT, &handler_, &data_);
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  }
  ~SilenceHdf5() {
    H5Eclear2(H5E_DEFAULT);
    H5Eset_auto2(H5E_DEFAULT, handler_, data_);
  }
  SilenceHdf5(const SilenceHdf5&) = delete;
  SilenceHdf5& operator=(const SilenceHdf5&) = delete;

 private:
  H5E_auto2_t handler_ = nullptr;
  void* data_ = nullptr;
};

std::string number_text(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

std::string shape_text(const std::vector<hsize_t>& dims) {
  if (dims.empty()) return "a scalar";
  std::string s;
  for (std::size_t k = 0; k < dims.size(); ++k)
    s += (k ? " x " : "") + std::to_string(static_cast<unsigned long long>(dims[k]));
  return s;
}

std::string class_text(H5T_class_t c) {
  switch (c) {
    case H5T_INTEGER:
      return "integers";
    case H5T_FLOAT:
      return "floating-point numbers";
    case H5T_STRING:
      return "strings";
    case H5T_COMPOUND:
      return "a compound type";
    default:
      return "a non-numeric type";
  }
}

// An open dataset with its shape and type class.
struct Dataset {
  std::string name;
  std::vector<hsize_t> dims;
  H5T_class_t type_class = H5T_NO_CLASS;
};

class Hdf5Reader {
 public:
  explicit Hdf5Reader(std::string path) : path_(std::move(path)), file_(open(), H5Fclose) {}

  bool has(const std::string& name) const {
    return H5Lexists(file_.get(), name.c_str(), H5P_DEFAULT) > 0;
  }

  [[noreturn]] void fail(const std::string& dataset, const std::string& message) const {
    throw InputError(path_ + ": dataset '" + dataset + "': " + message);
  }

  // Reads dataset `name` into `out` as `memory_type`, after checking its class and shape:
  // `columns` 0 means one-dimensional (N), otherwise two-dimensional N x columns. `rows` < 0
  // accepts any N (returned), otherwise N must equal it.
  // Only the rows of `part` are read (a hyperslab); `first` returns the first one.
  template <class T>
  long long read(const std::string& name, H5T_class_t want, hid_t memory_type, int columns,
                 long long rows, std::vector<T>& out, const std::string& expected,
                 FilePart part = {}, long long* first = nullptr) const {
    const Hid set(H5Dopen2(file_.get(), name.c_str(), H5P_DEFAULT), H5Dclose);
    if (!set.valid())
      fail(name, "expected a dataset of " + expected + ", got something else (a group?)");
    const Hid type(H5Dget_type(set.get()), H5Tclose);
    const Hid space(H5Dget_space(set.get()), H5Sclose);
    if (!type.valid() || !space.valid()) fail(name, "cannot read its type or shape");
    const H5T_class_t cls = H5Tget_class(type.get());
    const int rank = H5Sget_simple_extent_ndims(space.get());
    std::vector<hsize_t> dims(rank > 0 ? rank : 0);
    if (rank > 0) H5Sget_simple_extent_dims(space.get(), dims.data(), nullptr);
    if (cls != want) fail(name, "expected " + expected + ", got " + class_text(cls));
    const bool shape_ok =
        columns == 0 ? rank == 1 : (rank == 2 && dims[1] == static_cast<hsize_t>(columns));
    if (!shape_ok || (rows >= 0 && dims[0] != static_cast<hsize_t>(rows))) {
      std::string want_shape = (rows >= 0 ? std::to_string(rows) : std::string("N"));
      if (columns > 0) want_shape += " x " + std::to_string(columns);
      fail(name, "expected shape " + want_shape + " (" + expected + "), got " + shape_text(dims));
    }
    const long long n = static_cast<long long>(dims[0]);
    const auto [begin, end] = part.rows(n);
    if (first != nullptr) *first = begin;
    const hsize_t cols = columns > 0 ? columns : 1;
    out.assign(static_cast<std::size_t>(end - begin) * cols, T{});
    if (out.empty()) return n;
    const hsize_t start[2] = {static_cast<hsize_t>(begin), 0},
                  count[2] = {static_cast<hsize_t>(end - begin), cols};
    const Hid memory(H5Screate_simple(columns > 0 ? 2 : 1, count, nullptr), H5Sclose);
    if (!memory.valid() ||
        H5Sselect_hyperslab(space.get(), H5S_SELECT_SET, start, nullptr, count, nullptr) < 0 ||
        H5Dread(set.get(), memory_type, memory.get(), space.get(), H5P_DEFAULT, out.data()) < 0)
      fail(name, "cannot read the values (" + expected + ")");
    return n;
  }

 private:
  hid_t open() const {
    std::error_code ec;
    if (!std::filesystem::is_regular_file(path_, ec))
      throw InputError("cannot open particle file '" + path_ +
                       "': it does not exist or is not a regular file");
    const htri_t is_hdf5 = H5Fis_hdf5(path_.c_str());
    if (is_hdf5 <= 0)
      throw InputError(path_ +
                       ": expected an HDF5 file (datasets 'position' N x 3 and 'radius' "
                       "N), got a file that is not HDF5 or cannot be read");
    const hid_t f = H5Fopen(path_.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
    if (f < 0) throw InputError(path_ + ": cannot open the HDF5 file for reading");
    return f;
  }

  std::string path_;
  Hid file_;
};

void write_dataset(hid_t file, const std::string& path, const char* name, hid_t file_type,
                   hid_t memory_type, std::vector<hsize_t> dims, const void* data) {
  const Hid space(H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr), H5Sclose);
  const Hid set(space.valid() ? H5Dcreate2(file, name, file_type, space.get(), H5P_DEFAULT,
                                           H5P_DEFAULT, H5P_DEFAULT)
                              : -1,
                H5Dclose);
  if (!set.valid() || H5Dwrite(set.get(), memory_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data) < 0)
    throw InputError("cannot write dataset '" + std::string(name) + "' of '" + path + "'");
}

/// The root attributes provenance_<key> (strings; provenance_ranks int64) and
/// provenance_written_time of a file written by one process.
void write_provenance(hid_t file, const std::string& path, const Provenance& p) {
  auto entries = p.entries();
  entries.emplace_back("written_time", utc_now());
  for (const auto& [key, value] : entries) {
    const std::string name = "provenance_" + key;
    const bool ranks = key == "ranks";
    const std::int64_t n = p.ranks;
    const Hid type(ranks ? H5Tcopy(H5T_STD_I64LE) : H5Tcopy(H5T_C_S1), H5Tclose);
    if (!ranks && type.valid()) H5Tset_size(type.get(), std::max<std::size_t>(value.size(), 1));
    const Hid space(H5Screate(H5S_SCALAR), H5Sclose);
    const Hid attr(type.valid() && space.valid() ? H5Acreate2(file, name.c_str(), type.get(),
                                                              space.get(), H5P_DEFAULT, H5P_DEFAULT)
                                                 : -1,
                   H5Aclose);
    const std::string text = value.empty() ? std::string(1, '\0') : value;
    const herr_t status = !attr.valid() ? -1
                          : ranks       ? H5Awrite(attr.get(), H5T_NATIVE_INT64, &n)
                                        : H5Awrite(attr.get(), type.get(), text.data());
    if (status < 0) throw InputError("cannot write attribute '" + name + "' of '" + path + "'");
  }
}

}  // namespace

bool is_hdf5_path(const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return ext == ".h5" || ext == ".hdf5";
}

int format_particle_csv_row(char (&row)[128], const Vec3& x, double radius) {
  return std::snprintf(row, sizeof row, "%.17g,%.17g,%.17g,%.17g\n", x.x, x.y, x.z, radius);
}

void write_particle_csv(const std::string& path, const SpecimenParticles& s) {
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (!f) throw InputError("cannot write particle file '" + path + "': " + std::strerror(errno));
  errno = 0;
  bool ok = std::fputs(kParticleCsvHeader, f) >= 0;
  char row[128];
  for (std::size_t i = 0; ok && i < s.size(); ++i) {
    format_particle_csv_row(row, s.x[i], s.radius[i]);
    ok = std::fputs(row, f) >= 0;
  }
  int err = ok ? 0 : errno;
  if (std::fclose(f) != 0 && ok) ok = false, err = errno;
  if (!ok)  // a full disk, say: an output failure (exit 1), not bad input
    throw OutputError("cannot write particle file '" + path +
                      "': " + std::strerror(err != 0 ? err : EIO));
}

void write_specimen_hdf5(const std::string& path, const SpecimenParticles& s,
                         const std::vector<std::array<std::int64_t, 2>>& bonds,
                         const Provenance* provenance) {
  const SilenceHdf5 quiet;
  const Hid file(H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT), H5Fclose);
  if (!file.valid()) throw InputError("cannot write particle file '" + path + "'");
  const hsize_t n = s.size();
  std::vector<double> xyz(3 * s.size());
  for (std::size_t i = 0; i < s.size(); ++i)
    for (int k = 0; k < 3; ++k) xyz[3 * i + k] = s.x[i][k];
  write_dataset(file.get(), path, "position", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, {n, 3},
                xyz.data());
  write_dataset(file.get(), path, "radius", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, {n},
                s.radius.data());
  if (!bonds.empty())
    write_dataset(file.get(), path, "bonds", H5T_STD_I64LE, H5T_NATIVE_INT64,
                  {static_cast<hsize_t>(bonds.size()), 2}, bonds.data());
  if (provenance) write_provenance(file.get(), path, *provenance);
  if (H5Fflush(file.get(), H5F_SCOPE_LOCAL) < 0)
    throw InputError("cannot write particle file '" + path + "'");
}

namespace {

// The particle rows of `part` (positions from 'position' or 'x', 'y', 'z'); the total count n.
long long read_positions(const Hdf5Reader& in, FilePart part, std::vector<Vec3>& x,
                         long long& first) {
  const std::string doubles = "floating-point numbers (m)";
  long long n = 0;
  if (in.has("position")) {
    std::vector<double> xyz;
    n = in.read("position", H5T_FLOAT, H5T_NATIVE_DOUBLE, 3, -1, xyz, doubles, part, &first);
    x.resize(xyz.size() / 3);
    for (std::size_t i = 0; i < x.size(); ++i) x[i] = {xyz[3 * i], xyz[3 * i + 1], xyz[3 * i + 2]};
  } else if (in.has("x") || in.has("y") || in.has("z")) {
    std::vector<double> c[3];
    const char* names[3] = {"x", "y", "z"};
    for (int k = 0; k < 3; ++k) {
      if (!in.has(names[k]))
        in.fail(names[k], "missing (expected 'position' N x 3, or all three of 'x', 'y', 'z')");
      n = in.read(names[k], H5T_FLOAT, H5T_NATIVE_DOUBLE, 0, k == 0 ? -1 : n, c[k], doubles, part,
                  &first);
    }
    x.resize(c[0].size());
    for (std::size_t i = 0; i < x.size(); ++i) x[i] = {c[0][i], c[1][i], c[2][i]};
  } else {
    in.fail("position", "missing (expected N x 3 " + doubles + ", or datasets 'x', 'y', 'z')");
  }
  if (n == 0) in.fail("position", "expected at least one particle, got 0 rows");
  return n;
}

// The rows of `part` of 'bonds', checked against the particle count n.
void read_bonds(const Hdf5Reader& in, FilePart part, long long n,
                std::vector<std::array<std::int64_t, 2>>& bonds) {
  std::vector<std::int64_t> ids;
  long long first = 0;
  in.read("bonds", H5T_INTEGER, H5T_NATIVE_INT64, 2, -1, ids, "integer particle ids", part, &first);
  bonds.resize(ids.size() / 2);
  for (std::size_t b = 0; b < bonds.size(); ++b) {
    const std::int64_t i = ids[2 * b], j = ids[2 * b + 1];
    if (i < 0 || j < 0 || i >= n || j >= n || i == j)
      in.fail("bonds", "expected pairs of distinct particle ids in [0, " + std::to_string(n) +
                           "), got [" + std::to_string(i) + ", " + std::to_string(j) + "] in row " +
                           std::to_string(first + static_cast<long long>(b)));
    bonds[b] = {i, j};
  }
}

}  // namespace

SpecimenFile read_specimen_hdf5_part(const std::string& path, FilePart part,
                                     std::int64_t& first_row, std::int64_t& n_total) {
  const SilenceHdf5 quiet;
  const Hdf5Reader in(path);
  SpecimenFile out;
  SpecimenParticles& s = out.particles;
  long long first = 0;
  const long long n = read_positions(in, part, s.x, first);
  if (!in.has("radius"))
    in.fail("radius",
            "missing (expected N = " + std::to_string(n) + " floating-point numbers (m))");
  in.read("radius", H5T_FLOAT, H5T_NATIVE_DOUBLE, 0, n, s.radius, "floating-point numbers (m)",
          part);
  for (std::size_t i = 0; i < s.x.size(); ++i) {
    const std::string row = std::to_string(first + static_cast<long long>(i));
    for (int k = 0; k < 3; ++k)
      if (!std::isfinite(s.x[i][k]))
        in.fail(in.has("position") ? "position" : std::string(1, "xyz"[k]),
                "expected finite values, got a non-finite one in row " + row);
    if (!(s.radius[i] > 0 && std::isfinite(s.radius[i])))
      in.fail("radius",
              "expected finite values > 0, got " + number_text(s.radius[i]) + " in row " + row);
  }
  if (in.has("bonds")) read_bonds(in, part, n, out.bonds);
  first_row = first;
  n_total = n;
  return out;
}

SpecimenFile read_specimen_hdf5(const std::string& path) {
  std::int64_t first = 0, n = 0;
  return read_specimen_hdf5_part(path, {}, first, n);
}

namespace {

/// How far from the origin, in smallest radii, a particle may lie (docs/scenario.md, "Limits"):
/// beyond it positions lose their resolution (a double's 1e-16 times 1e9 radii leaves 1e-7 of a
/// radius) and the neighbour grid its meaning.
constexpr double kMaxReach = 1e9;

}  // namespace

std::string particle_extent_error(const std::vector<Vec3>& x, const std::vector<double>& radius,
                                  const std::vector<std::int64_t>& ids, double smallest_radius,
                                  const std::string& path) {
  const auto name = [&](std::size_t i) { return ids.empty() ? std::int64_t(i) : ids[i]; };
  for (std::size_t i = 0; i < radius.size(); ++i)
    if (!(radius[i] >= 1e-30 && radius[i] <= 1e30))
      return path + ": particle " + std::to_string(name(i)) +
             ": radius: expected a number in [1e-30, 1e30] (m), got " + std::to_string(radius[i]);
  for (std::size_t i = 0; i < x.size(); ++i) {
    const double reach = std::max({std::abs(x[i].x), std::abs(x[i].y), std::abs(x[i].z)});
    if (reach <= kMaxReach * smallest_radius) continue;
    char text[320];
    std::snprintf(text, sizeof text,
                  ": particle %lld at (%.6g, %.6g, %.6g) m lies %.3g smallest radii (%.3g m) "
                  "from the origin, expected at most %.0e (positions and radii in the same "
                  "unit?)",
                  static_cast<long long>(name(i)), x[i].x, x[i].y, x[i].z, reach / smallest_radius,
                  smallest_radius, kMaxReach);
    return path + text;
  }
  return {};
}

void check_particle_extent(const SpecimenParticles& s, const std::string& path) {
  double smallest = std::numeric_limits<double>::infinity();
  for (double r : s.radius) smallest = std::min(smallest, r);
  const std::string error = particle_extent_error(s.x, s.radius, {}, smallest, path);
  if (!error.empty()) throw InputError(error);
}

SpecimenParticles read_specimen_file(const std::string& path) {
  SpecimenSpec spec;  // the default particle limit: a regular file of bounded size (ddem stats)
  spec.file = path;
  check_particle_file(spec);  // stat only: a FIFO or device never blocks the read below
  if (is_hdf5_path(path)) return read_specimen_hdf5(path).particles;
  return read_particle_csv(path);
}

void write_specimen_file(const std::string& path, const SpecimenParticles& s,
                         const Provenance* provenance) {
  if (is_hdf5_path(path))
    write_specimen_hdf5(path, s, {}, provenance);
  else
    write_particle_csv(path, s);
}

}  // namespace ddem
