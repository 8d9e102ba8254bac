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
  template <class T>
  long long read(const std::string& name, H5T_class_t want, hid_t memory_type, int columns,
                 long long rows, std::vector<T>& out, const std::string& expected) const {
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
    out.assign(static_cast<std::size_t>(n) * (columns > 0 ? columns : 1), T{});
    if (!out.empty() &&
        H5Dread(set.get(), memory_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, out.data()) < 0)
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

}  // namespace

bool is_hdf5_path(const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return ext == ".h5" || ext == ".hdf5";
}

void write_particle_csv(const std::string& path, const SpecimenParticles& s) {
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (!f) throw InputError("cannot write particle file '" + path + "': " + std::strerror(errno));
  bool ok = std::fputs("x,y,z,radius\n", f) >= 0;
  for (std::size_t i = 0; ok && i < s.size(); ++i)
    ok =
        std::fprintf(f, "%.17g,%.17g,%.17g,%.17g\n", s.x[i].x, s.x[i].y, s.x[i].z, s.radius[i]) > 0;
  if (std::fclose(f) != 0) ok = false;
  if (!ok) throw InputError("cannot write particle file '" + path + "' (disk full?)");
}

void write_specimen_hdf5(const std::string& path, const SpecimenParticles& s,
                         const std::vector<std::array<std::int64_t, 2>>& bonds) {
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
  if (H5Fflush(file.get(), H5F_SCOPE_LOCAL) < 0)
    throw InputError("cannot write particle file '" + path + "'");
}

SpecimenFile read_specimen_hdf5(const std::string& path) {
  const SilenceHdf5 quiet;
  const Hdf5Reader in(path);
  SpecimenFile out;
  SpecimenParticles& s = out.particles;
  const std::string doubles = "floating-point numbers (m)";
  long long n = 0;
  if (in.has("position")) {
    std::vector<double> xyz;
    n = in.read("position", H5T_FLOAT, H5T_NATIVE_DOUBLE, 3, -1, xyz, doubles);
    s.x.resize(static_cast<std::size_t>(n));
    for (std::size_t i = 0; i < s.x.size(); ++i)
      s.x[i] = {xyz[3 * i], xyz[3 * i + 1], xyz[3 * i + 2]};
  } else if (in.has("x") || in.has("y") || in.has("z")) {
    std::vector<double> c[3];
    const char* names[3] = {"x", "y", "z"};
    for (int k = 0; k < 3; ++k) {
      if (!in.has(names[k]))
        in.fail(names[k], "missing (expected 'position' N x 3, or all three of 'x', 'y', 'z')");
      n = in.read(names[k], H5T_FLOAT, H5T_NATIVE_DOUBLE, 0, k == 0 ? -1 : n, c[k], doubles);
    }
    s.x.resize(static_cast<std::size_t>(n));
    for (std::size_t i = 0; i < s.x.size(); ++i) s.x[i] = {c[0][i], c[1][i], c[2][i]};
  } else {
    in.fail("position", "missing (expected N x 3 " + doubles + ", or datasets 'x', 'y', 'z')");
  }
  if (n == 0) in.fail("position", "expected at least one particle, got 0 rows");
  if (!in.has("radius"))
    in.fail("radius", "missing (expected N = " + std::to_string(n) + " " + doubles + ")");
  in.read("radius", H5T_FLOAT, H5T_NATIVE_DOUBLE, 0, n, s.radius, doubles);
  for (std::size_t i = 0; i < s.x.size(); ++i) {
    for (int k = 0; k < 3; ++k)
      if (!std::isfinite(s.x[i][k]))
        in.fail(in.has("position") ? "position" : std::string(1, "xyz"[k]),
                "expected finite values, got a non-finite one in row " + std::to_string(i));
    if (!(s.radius[i] > 0 && std::isfinite(s.radius[i])))
      in.fail("radius", "expected finite values > 0, got " + number_text(s.radius[i]) + " in row " +
                            std::to_string(i));
  }
  if (in.has("bonds")) {
    std::vector<std::int64_t> ids;
    const long long m =
        in.read("bonds", H5T_INTEGER, H5T_NATIVE_INT64, 2, -1, ids, "integer particle ids");
    out.bonds.resize(static_cast<std::size_t>(m));
    for (std::size_t b = 0; b < out.bonds.size(); ++b) {
      const std::int64_t i = ids[2 * b], j = ids[2 * b + 1];
      if (i < 0 || j < 0 || i >= n || j >= n || i == j)
        in.fail("bonds", "expected pairs of distinct particle ids in [0, " + std::to_string(n) +
                             "), got [" + std::to_string(i) + ", " + std::to_string(j) +
                             "] in row " + std::to_string(b));
      out.bonds[b] = {i, j};
    }
  }
  return out;
}

namespace {

/// How far from the origin, in smallest radii, a particle may lie (docs/scenario.md, "Limits"):
/// beyond it positions lose their resolution (a double's 1e-16 times 1e9 radii leaves 1e-7 of a
/// radius) and the neighbour grid its meaning.
constexpr double kMaxReach = 1e9;

}  // namespace

void check_particle_extent(const SpecimenParticles& s, const std::string& path) {
  double rho_min = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < s.radius.size(); ++i) {
    if (!(s.radius[i] >= 1e-30 && s.radius[i] <= 1e30))
      throw InputError(path + ": particle " + std::to_string(i) +
                       ": radius: expected a number in [1e-30, 1e30] (m), got " +
                       std::to_string(s.radius[i]));
    rho_min = std::min(rho_min, s.radius[i]);
  }
  for (std::size_t i = 0; i < s.x.size(); ++i) {
    const double reach = std::max({std::abs(s.x[i].x), std::abs(s.x[i].y), std::abs(s.x[i].z)});
    if (reach <= kMaxReach * rho_min) continue;
    char text[320];
    std::snprintf(text, sizeof text,
                  ": particle %zu at (%.6g, %.6g, %.6g) m lies %.3g smallest radii (%.3g m) from "
                  "the origin, expected at most %.0e (positions and radii in the same unit?)",
                  i, s.x[i].x, s.x[i].y, s.x[i].z, reach / rho_min, rho_min, kMaxReach);
    throw InputError(path + text);
  }
}

SpecimenParticles read_specimen_file(const std::string& path) {
  if (is_hdf5_path(path)) return read_specimen_hdf5(path).particles;
  return read_particle_csv(path);
}

void write_specimen_file(const std::string& path, const SpecimenParticles& s) {
  if (is_hdf5_path(path))
    write_specimen_hdf5(path, s);
  else
    write_particle_csv(path, s);
}

}  // namespace ddem
