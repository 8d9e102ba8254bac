#include "ddem/output.hpp"

#include <hdf5.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string_view>
#include <system_error>
#include <type_traits>
#include <utility>

namespace ddem {

namespace fs = std::filesystem;

namespace {

// Particle fields are written straight from their vectors, which needs packed doubles.
static_assert(sizeof(Vec3) == 3 * sizeof(double) && std::is_standard_layout_v<Vec3>);
static_assert(sizeof(Sym3) == 6 * sizeof(double) && std::is_standard_layout_v<Sym3>);

constexpr const char* kVoigtOrder = "xx yy zz xy yz xz";
constexpr const char* kTensor6Order = "xx xy xz yy yz zz";

// Owns one HDF5 identifier and closes it with the matching H5?close on every path.
class H5Handle {
 public:
  using Closer = herr_t (*)(hid_t);
  H5Handle() = default;
  H5Handle(hid_t id, Closer closer) : id_(id), closer_(closer) {}
  H5Handle(H5Handle&& o) noexcept
      : id_(std::exchange(o.id_, H5I_INVALID_HID)), closer_(o.closer_) {}
  H5Handle& operator=(H5Handle&& o) noexcept {
    if (this != &o) {
      close();
      id_ = std::exchange(o.id_, H5I_INVALID_HID);
      closer_ = o.closer_;
    }
    return *this;
  }
  H5Handle(const H5Handle&) = delete;
  H5Handle& operator=(const H5Handle&) = delete;
  ~H5Handle() { close(); }

  hid_t get() const { return id_; }
  /// Closes now; the status matters for a file, whose close flushes the data.
  herr_t close() noexcept {
    herr_t status = 0;
    if (id_ >= 0) status = closer_(id_);
    id_ = H5I_INVALID_HID;
    return status;
  }

 private:
  hid_t id_ = H5I_INVALID_HID;
  Closer closer_ = nullptr;
};

// Turns HDF5's automatic error-stack printing off for one write (failures become exceptions
// carrying the stack's innermost message instead) and restores the caller's setting.
class QuietHdf5Errors {
 public:
  QuietHdf5Errors() {
    H5Eget_auto2(H5E_DEFAULT, &func_, &data_);
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  }
  ~QuietHdf5Errors() { H5Eset_auto2(H5E_DEFAULT, func_, data_); }
  QuietHdf5Errors(const QuietHdf5Errors&) = delete;
  QuietHdf5Errors& operator=(const QuietHdf5Errors&) = delete;

 private:
  H5E_auto2_t func_ = nullptr;
  void* data_ = nullptr;
};

// The innermost entry of the current HDF5 error stack (the actual cause), then clears it.
std::string take_hdf5_error() {
  std::string detail;
  auto innermost = [](unsigned n, const H5E_error2_t* e, void* out) -> herr_t {
    if (n == 0 && e->desc != nullptr) *static_cast<std::string*>(out) = e->desc;
    return 0;
  };
  H5Ewalk2(H5E_DEFAULT, H5E_WALK_UPWARD, innermost, &detail);
  H5Eclear2(H5E_DEFAULT);
  return detail;
}

// One snapshot file open for a collective write: every rank holds rows [offset, offset + n)
// of N-row datasets.
class SnapshotFile {
 public:
  SnapshotFile(MPI_Comm comm, std::string path, hsize_t n_global, hsize_t offset, hsize_t n_local)
      : path_(std::move(path)), n_global_(n_global), offset_(offset), n_local_(n_local) {
    H5Handle fapl = check(H5Pcreate(H5P_FILE_ACCESS), H5Pclose, "create a file access list");
    check(H5Pset_fapl_mpio(fapl.get(), comm, MPI_INFO_NULL), "select the MPI-IO driver");
    // Metadata written once by one rank rather than by all.
    check(H5Pset_coll_metadata_write(fapl.get(), true), "enable collective metadata writes");
    file_ = check(H5Fcreate(path_.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, fapl.get()), H5Fclose,
                  "create the file");
    dxpl_ = check(H5Pcreate(H5P_DATASET_XFER), H5Pclose, "create a transfer list");
    check(H5Pset_dxpl_mpio(dxpl_.get(), H5FD_MPIO_COLLECTIVE), "select collective transfers");
    dcpl_ = check(H5Pcreate(H5P_DATASET_CREATE), H5Pclose, "create a dataset creation list");
    // Every element is written right away; a fill pass would write each dataset twice.
    check(H5Pset_fill_time(dcpl_.get(), H5D_FILL_TIME_NEVER), "disable fill values");
  }

  /// Collective: creates dataset `name` (N x cols, or N if cols == 1) of file type `file_type`
  /// and writes this rank's rows from `data` (n_local x cols values of `mem_type`).
  /// `components`, if given, is stored as a string attribute naming the columns.
  void dataset(const char* name, hid_t file_type, hid_t mem_type, hsize_t cols, const void* data,
               const char* components = nullptr) {
    const std::string what = std::string("dataset '") + name + "'";
    const int rank = cols == 1 ? 1 : 2;
    const hsize_t file_dims[2] = {n_global_, cols};
    H5Handle file_space = check(H5Screate_simple(rank, file_dims, nullptr), H5Sclose,
                                "create the file dataspace of " + what);
    H5Handle dset = check(H5Dcreate2(file_.get(), name, file_type, file_space.get(), H5P_DEFAULT,
                                     dcpl_.get(), H5P_DEFAULT),
                          H5Dclose, "create " + what);
    // A rank without rows still takes part, with empty selections (a 0-row dataspace is not a
    // valid memory space in every HDF5 version, so it gets one row and selects none).
    const hsize_t mem_dims[2] = {std::max<hsize_t>(n_local_, 1), cols};
    H5Handle mem_space = check(H5Screate_simple(rank, mem_dims, nullptr), H5Sclose,
                               "create the memory dataspace of " + what);
    if (n_local_ > 0) {
      const hsize_t start[2] = {offset_, 0};
      const hsize_t count[2] = {n_local_, cols};
      check(H5Sselect_hyperslab(file_space.get(), H5S_SELECT_SET, start, nullptr, count, nullptr),
            "select this rank's rows of " + what);
    } else {
      check(H5Sselect_none(file_space.get()), "select no rows of " + what);
      check(H5Sselect_none(mem_space.get()), "select no rows of " + what);
    }
    // An empty dataset has no storage to write to (HDF5 reports an address overflow); every
    // rank knows N, so all skip the collective write together.
    if (n_global_ > 0) {
      const double dummy = 0;  // some HDF5 versions reject a null buffer even for no elements
      check(H5Dwrite(dset.get(), mem_type, mem_space.get(), file_space.get(), dxpl_.get(),
                     data != nullptr ? data : &dummy),
            "write " + what);
    }
    if (components != nullptr) string_attribute(dset.get(), "components", components, what);
  }

  /// Collective: a scalar attribute of the root group (every rank passes the same value).
  void scalar_attribute(const char* name, hid_t file_type, hid_t mem_type, const void* value) {
    const std::string what = std::string("attribute '") + name + "'";
    H5Handle space = check(H5Screate(H5S_SCALAR), H5Sclose, "create the dataspace of " + what);
    H5Handle attr =
        check(H5Acreate2(file_.get(), name, file_type, space.get(), H5P_DEFAULT, H5P_DEFAULT),
              H5Aclose, "create " + what);
    check(H5Awrite(attr.get(), mem_type, value), "write " + what);
  }

  /// Collective: closes the file (flushing it); failure throws.
  void close() {
    dcpl_.close();
    dxpl_.close();
    check(file_.close(), "close (flush) the file");
  }

 private:
  void string_attribute(hid_t loc, const char* name, const std::string& value,
                        const std::string& owner) {
    const std::string what = std::string("attribute '") + name + "' of " + owner;
    H5Handle type = check(H5Tcopy(H5T_C_S1), H5Tclose, "copy the string type of " + what);
    check(H5Tset_size(type.get(), value.size()), "size the string type of " + what);
    H5Handle space = check(H5Screate(H5S_SCALAR), H5Sclose, "create the dataspace of " + what);
    H5Handle attr = check(H5Acreate2(loc, name, type.get(), space.get(), H5P_DEFAULT, H5P_DEFAULT),
                          H5Aclose, "create " + what);
    check(H5Awrite(attr.get(), type.get(), value.data()), "write " + what);
  }

  [[noreturn]] void fail(const std::string& what) const {
    const std::string detail = take_hdf5_error();
    throw std::runtime_error("HDF5 snapshot '" + path_ + "': failed to " + what +
                             (detail.empty() ? "" : " (" + detail + ")"));
  }
  H5Handle check(hid_t id, H5Handle::Closer closer, const std::string& what) const {
    if (id < 0) fail(what);
    return H5Handle(id, closer);
  }
  void check(herr_t status, const std::string& what) const {
    if (status < 0) fail(what);
  }

  std::string path_;
  hsize_t n_global_, offset_, n_local_;
  H5Handle file_, dxpl_, dcpl_;
};

std::string snapshot_name(std::int64_t step) {
  char name[48];
  std::snprintf(name, sizeof name, "snap_%09lld.h5", static_cast<long long>(step));
  return name;
}

std::string format_double(double v) {
  char text[32];
  std::snprintf(text, sizeof text, "%.17g", v);
  return text;
}

// Rank 0 decides, every rank learns the outcome: an empty string means success.
std::string broadcast_error(MPI_Comm comm, std::string error) {
  unsigned long length = error.size();
  MPI_Bcast(&length, 1, MPI_UNSIGNED_LONG, 0, comm);
  error.resize(length);
  if (length > 0) MPI_Bcast(error.data(), static_cast<int>(length), MPI_CHAR, 0, comm);
  return error;
}

bool store_is_consistent(const ParticleStore& p) {
  const std::size_t n = p.n_owned;
  return p.gid.size() >= n && p.radius.size() >= n && p.x0.size() >= n && p.x.size() >= n &&
         p.v.size() >= n && p.w.size() >= n && p.strain.size() >= n && p.stress.size() >= n &&
         p.n_contacts.size() >= n && p.n_broken.size() >= n;
}

// XDMF Tensor6 lists the upper triangle row by row; our Voigt order lists the diagonal first.
std::vector<double> to_tensor6(const std::vector<Sym3>& t, std::size_t n) {
  std::vector<double> out(6 * n);
  for (std::size_t i = 0; i < n; ++i) {
    const Sym3& s = t[i];
    double* o = &out[6 * i];
    o[0] = s.xx, o[1] = s.xy, o[2] = s.xz, o[3] = s.yy, o[4] = s.yz, o[5] = s.zz;
  }
  return out;
}

}  // namespace

// ---- SnapshotWriter ----

SnapshotWriter::SnapshotWriter(MPI_Comm comm, std::string directory)
    : comm_(comm), directory_(std::move(directory)) {
  MPI_Comm_rank(comm_, &rank_);
  std::string error;
  if (rank_ == 0) {
    const fs::path dir = fs::path(directory_) / "snapshots";
    std::error_code ec;
    fs::create_directories(dir, ec);
    if (ec || !fs::is_directory(dir)) {
      error = "cannot create snapshot directory '" + dir.string() + "'" +
              (ec ? ": " + ec.message() : ": not a directory");
    }
  }
  // The broadcast doubles as the barrier: nobody writes before the directory exists.
  error = broadcast_error(comm_, std::move(error));
  if (!error.empty()) throw std::runtime_error(error);
}

void SnapshotWriter::write(const ParticleStore& p, double time, std::int64_t step) {
  // Decided together, so that one bad rank cannot leave the others in a collective call.
  int ok = store_is_consistent(p) ? 1 : 0;
  MPI_Allreduce(MPI_IN_PLACE, &ok, 1, MPI_INT, MPI_MIN, comm_);
  if (!ok) {
    throw std::invalid_argument(
        "SnapshotWriter: a rank's particle fields are shorter than its n_owned");
  }

  const auto n_local = static_cast<std::int64_t>(p.n_owned);
  std::int64_t offset = 0, n_global = 0;
  MPI_Exscan(&n_local, &offset, 1, MPI_INT64_T, MPI_SUM, comm_);
  if (rank_ == 0) offset = 0;  // MPI_Exscan leaves rank 0's result undefined
  MPI_Allreduce(&n_local, &n_global, 1, MPI_INT64_T, MPI_SUM, comm_);

  const std::string relative = "snapshots/" + snapshot_name(step);
  const fs::path final_path = fs::path(directory_) / relative;
  const fs::path tmp_path = fs::path(final_path.string() + ".tmp");
  const std::size_t n = p.n_owned;

  std::vector<double> displacement(3 * n);
  for (std::size_t i = 0; i < n; ++i) {
    for (int k = 0; k < 3; ++k) displacement[3 * i + k] = p.x[i][k] - p.x0[i][k];
  }
  std::vector<std::int64_t> connectivity(n);
  for (std::size_t i = 0; i < n; ++i) connectivity[i] = offset + static_cast<std::int64_t>(i);

  {
    QuietHdf5Errors quiet;
    SnapshotFile file(comm_, tmp_path.string(), static_cast<hsize_t>(n_global),
                      static_cast<hsize_t>(offset), static_cast<hsize_t>(n_local));
    file.dataset("id", H5T_STD_I64LE, H5T_NATIVE_INT64, 1, p.gid.data());
    file.dataset("position", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, 3, p.x.data());
    file.dataset("displacement", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, 3, displacement.data());
    file.dataset("velocity", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, 3, p.v.data());
    file.dataset("angular_velocity", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, 3, p.w.data());
    file.dataset("radius", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, 1, p.radius.data());
    file.dataset("stress", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, 6, p.stress.data(), kVoigtOrder);
    file.dataset("strain", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, 6, p.strain.data(), kVoigtOrder);
    file.dataset("contacts", H5T_STD_I32LE, H5T_NATIVE_INT32, 1, p.n_contacts.data());
    file.dataset("broken_bonds", H5T_STD_I32LE, H5T_NATIVE_INT32, 1, p.n_broken.data());
    file.dataset("stress_xdmf", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, 6,
                 to_tensor6(p.stress, n).data(), kTensor6Order);
    file.dataset("strain_xdmf", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, 6,
                 to_tensor6(p.strain, n).data(), kTensor6Order);
    file.dataset("connectivity", H5T_STD_I64LE, H5T_NATIVE_INT64, 1, connectivity.data());
    file.scalar_attribute("time", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, &time);
    file.scalar_attribute("step", H5T_STD_I64LE, H5T_NATIVE_INT64, &step);
    file.scalar_attribute("n_particles", H5T_STD_I64LE, H5T_NATIVE_INT64, &n_global);
    file.close();
  }

  // Every rank has closed the file before it gets its final name.
  MPI_Barrier(comm_);
  std::vector<Entry> next = entries_;
  const auto same =
      std::find_if(next.begin(), next.end(), [&](const Entry& e) { return e.file == relative; });
  if (same != next.end()) {
    *same = {relative, time, n_global};
  } else {
    next.push_back({relative, time, n_global});
  }

  std::string error;
  int renamed = 1;
  if (rank_ == 0) {
    std::error_code ec;
    fs::rename(tmp_path, final_path, ec);
    if (ec) {
      renamed = 0;
      error = "cannot rename '" + tmp_path.string() + "' to '" + final_path.string() +
              "': " + ec.message();
    } else {
      try {
        write_xdmf(next);
      } catch (const std::exception& e) {
        error = e.what();
      }
    }
  }
  MPI_Bcast(&renamed, 1, MPI_INT, 0, comm_);
  error = broadcast_error(comm_, std::move(error));
  if (renamed) entries_ = std::move(next);
  if (!error.empty()) throw std::runtime_error(error);
}

void SnapshotWriter::write_xdmf(const std::vector<Entry>& entries) const {
  std::ostringstream x;
  x << "<?xml version=\"1.0\" ?>\n"
       "<!DOCTYPE Xdmf SYSTEM \"Xdmf.dtd\" []>\n"
       "<!-- ddem particles. Open with ParaView's Xdmf3 reader; draw the particles as spheres\n"
       "     with a Glyph filter (Sphere, Scale Array = radius, Scale Factor = 2). HDF5 paths are\n"
       "     relative to this file. stress and strain are read from the stress_xdmf and\n"
       "     strain_xdmf datasets, which hold them in XDMF Tensor6 order (xx xy xz yy yz zz). -->\n"
       "<Xdmf Version=\"3.0\">\n"
       "  <Domain>\n"
       "    <Grid Name=\"particles\" GridType=\"Collection\" CollectionType=\"Temporal\">\n";
  for (const Entry& e : entries) {
    const std::string n = std::to_string(e.n_global);
    const std::string name = fs::path(e.file).stem().string();
    auto item = [&](const std::string& dataset, const char* dims, const char* number_type,
                    int precision) {
      x << "          <DataItem Dimensions=\"" << n << dims << "\" NumberType=\"" << number_type
        << "\" Precision=\"" << precision << "\" Format=\"HDF\">" << e.file << ":/" << dataset
        << "</DataItem>\n";
    };
    auto attribute = [&](const char* label, const char* type, const std::string& dataset,
                         const char* dims, const char* number_type, int precision) {
      x << "        <Attribute Name=\"" << label << "\" AttributeType=\"" << type
        << "\" Center=\"Node\">\n";
      item(dataset, dims, number_type, precision);
      x << "        </Attribute>\n";
    };
    x << "      <Grid Name=\"" << name << "\" GridType=\"Uniform\">\n"
      << "        <Time Value=\"" << format_double(e.time) << "\"/>\n"
      << "        <Topology TopologyType=\"Polyvertex\" NumberOfElements=\"" << n
      << "\" NodesPerElement=\"1\">\n";
    item("connectivity", "", "Int", 8);
    x << "        </Topology>\n"
      << "        <Geometry GeometryType=\"XYZ\">\n";
    item("position", " 3", "Float", 8);
    x << "        </Geometry>\n";
    attribute("id", "Scalar", "id", "", "Int", 8);
    attribute("radius", "Scalar", "radius", "", "Float", 8);
    attribute("displacement", "Vector", "displacement", " 3", "Float", 8);
    attribute("velocity", "Vector", "velocity", " 3", "Float", 8);
    attribute("angular_velocity", "Vector", "angular_velocity", " 3", "Float", 8);
    attribute("stress", "Tensor6", "stress_xdmf", " 6", "Float", 8);
    attribute("strain", "Tensor6", "strain_xdmf", " 6", "Float", 8);
    attribute("contacts", "Scalar", "contacts", "", "Int", 4);
    attribute("broken_bonds", "Scalar", "broken_bonds", "", "Int", 4);
    x << "      </Grid>\n";
  }
  x << "    </Grid>\n"
       "  </Domain>\n"
       "</Xdmf>\n";

  const fs::path path = fs::path(directory_) / "particles.xdmf";
  const fs::path tmp = fs::path(path.string() + ".tmp");
  {
    std::ofstream out(tmp, std::ios::trunc);
    const std::string text = x.str();
    out.write(text.data(), static_cast<std::streamsize>(text.size()));
    out.close();
    if (!out) throw std::runtime_error("cannot write XDMF index '" + tmp.string() + "'");
  }
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) {
    throw std::runtime_error("cannot rename '" + tmp.string() + "' to '" + path.string() +
                             "': " + ec.message());
  }
}

// ---- TimeSeriesWriter ----

TimeSeriesWriter::TimeSeriesWriter(MPI_Comm comm, const std::string& path,
                                   std::vector<std::string> columns)
    : path_(path), n_columns_(columns.size()) {
  MPI_Comm_rank(comm, &rank_);
  if (columns.empty()) throw std::invalid_argument("TimeSeriesWriter '" + path + "': no columns");
  for (const std::string& c : columns) {
    if (c.empty() || c.find_first_of(",\"\r\n") != std::string::npos) {
      throw std::invalid_argument("TimeSeriesWriter '" + path + "': bad column name '" + c + "'");
    }
  }
  int error = 0;
  if (rank_ == 0) {
    file_ = std::fopen(path.c_str(), "w");
    if (file_ == nullptr) {
      error = errno != 0 ? errno : EIO;
    } else {
      std::string header;
      for (std::size_t i = 0; i < columns.size(); ++i) header += (i ? "," : "") + columns[i];
      header += '\n';
      if (std::fputs(header.c_str(), file_) < 0 || std::fflush(file_) != 0) {
        error = errno != 0 ? errno : EIO;
        std::fclose(file_);
        file_ = nullptr;
      }
    }
  }
  MPI_Bcast(&error, 1, MPI_INT, 0, comm);
  if (error != 0) {
    throw std::runtime_error("TimeSeriesWriter: cannot write '" + path +
                             "': " + std::strerror(error));
  }
}

TimeSeriesWriter::~TimeSeriesWriter() {
  if (file_ != nullptr) std::fclose(file_);
}

void TimeSeriesWriter::row(const std::vector<double>& values) {
  if (values.size() != n_columns_) {
    throw std::invalid_argument("TimeSeriesWriter '" + path_ + "': row of " +
                                std::to_string(values.size()) + " values for " +
                                std::to_string(n_columns_) + " columns");
  }
  if (file_ == nullptr) return;
  int status = 0;
  for (std::size_t i = 0; i < values.size() && status >= 0; ++i) {
    status = std::fprintf(file_, i == 0 ? "%.10g" : ",%.10g", values[i]);
  }
  if (status < 0 || std::fputc('\n', file_) == EOF || std::fflush(file_) != 0) {
    throw std::runtime_error("TimeSeriesWriter: cannot write a row to '" + path_ +
                             "': " + std::strerror(errno));
  }
}

}  // namespace ddem
