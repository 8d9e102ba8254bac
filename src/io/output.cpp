#include "ddem/io/output.hpp"

#include <hdf5.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string_view>
#include <system_error>
#include <type_traits>
#include <utility>

#include "ddem/parallel/collective.hpp"
#include "io/hdf5_io.hpp"
#include "io/text_file.hpp"

namespace ddem {

namespace fs = std::filesystem;

namespace {

// Particle fields are written straight from their vectors, which needs packed doubles.
static_assert(sizeof(Vec3) == 3 * sizeof(double) && std::is_standard_layout_v<Vec3>);
static_assert(sizeof(Sym3) == 6 * sizeof(double) && std::is_standard_layout_v<Sym3>);

constexpr const char* kVoigtOrder = "xx yy zz xy yz xz";
/// The tensor components as particles.xdmf names them: stress_xx, ..., in Voigt order.
constexpr const char* kComponents[6] = {"xx", "yy", "zz", "xy", "yz", "xz"};

std::string snapshot_name(std::int64_t step) {
  char name[48];
  std::snprintf(name, sizeof name, "snap_%09lld.h5", static_cast<long long>(step));
  return name;
}

bool store_is_consistent(const ParticleStore& p) {
  const std::size_t n = p.n_owned;
  return p.gid.size() >= n && p.radius.size() >= n && p.x0.size() >= n && p.x.size() >= n &&
         p.v.size() >= n && p.w.size() >= n && p.strain.size() >= n && p.stress.size() >= n &&
         p.n_contacts.size() >= n && p.n_broken.size() >= n;
}

// For ParaView each tensor component is also its own scalar dataset xdmf/<tensor>_<c>: the
// Xdmf3 reader keeps a Tensor6 in file order but labels it XX YY ZZ XY YZ XZ, the legacy reader
// reorders it as XDMF's xx xy xz yy yz zz, and neither names a 9-component Tensor's components;
// a scalar per component reads the same, by name, in both.
std::vector<double> component_of(const std::vector<Sym3>& t, std::size_t n, int c) {
  static constexpr double Sym3::*kMember[6] = {&Sym3::xx, &Sym3::yy, &Sym3::zz,
                                               &Sym3::xy, &Sym3::yz, &Sym3::xz};
  std::vector<double> out(n);
  for (std::size_t i = 0; i < n; ++i) out[i] = t[i].*kMember[c];
  return out;
}

/// Collective: throws on every rank if any rank's fields are short, decided together so that
/// one bad rank cannot leave the others in a collective call.
void check_every_store(MPI_Comm comm, const ParticleStore& p) {
  int ok = store_is_consistent(p) ? 1 : 0;
  MPI_Allreduce(MPI_IN_PLACE, &ok, 1, MPI_INT, MPI_MIN, comm);
  if (!ok) {
    throw std::invalid_argument(
        "SnapshotWriter: a rank's particle fields are shorter than its n_owned");
  }
}

/// Where this rank's rows go in the shared datasets, and how many rows there are in all.
struct Rows {
  std::int64_t offset = 0, n_global = 0;
};

/// Collective: this rank's first row (ranks in order) and the global count.
Rows place_rows(MPI_Comm comm, int rank, std::int64_t n_local) {
  Rows r;
  MPI_Exscan(&n_local, &r.offset, 1, MPI_INT64_T, MPI_SUM, comm);
  if (rank == 0) r.offset = 0;  // MPI_Exscan leaves rank 0's result undefined
  MPI_Allreduce(&n_local, &r.n_global, 1, MPI_INT64_T, MPI_SUM, comm);
  return r;
}

/// Collective: writes the snapshot's datasets and attributes to `tmp_path`, every rank its
/// rows at `rows.offset`, closed before it returns so that rank 0 may rename it.
void write_snapshot_file(MPI_Comm comm, const fs::path& tmp_path, const ParticleStore& p,
                         double time, std::int64_t step, const Rows& rows,
                         const Provenance* provenance) {
  const std::size_t n = p.n_owned;
  std::vector<double> displacement(3 * n);
  for (std::size_t i = 0; i < n; ++i) {
    for (int k = 0; k < 3; ++k) displacement[3 * i + k] = p.x[i][k] - p.x0[i][k];
  }
  std::vector<std::int64_t> connectivity(n);
  for (std::size_t i = 0; i < n; ++i) connectivity[i] = rows.offset + static_cast<std::int64_t>(i);

  h5::QuietErrors quiet;
  h5::ParallelWriter file(comm, tmp_path.string(), "HDF5 snapshot");
  file.enable_checksums();  // for verify_read_back
  const auto put = [&](const char* name, hid_t file_type, hid_t mem_type, std::size_t cols,
                       const void* data, const char* components = nullptr) {
    file.dataset(name, file_type, mem_type, cols, n, data, components);
  };
  put("id", H5T_STD_I64LE, H5T_NATIVE_INT64, 1, p.gid.data());
  put("position", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, 3, p.x.data());
  put("displacement", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, 3, displacement.data());
  put("velocity", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, 3, p.v.data());
  put("angular_velocity", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, 3, p.w.data());
  put("radius", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, 1, p.radius.data());
  put("stress", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, 6, p.stress.data(), kVoigtOrder);
  put("strain", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, 6, p.strain.data(), kVoigtOrder);
  put("contacts", H5T_STD_I32LE, H5T_NATIVE_INT32, 1, p.n_contacts.data());
  put("broken_bonds", H5T_STD_I32LE, H5T_NATIVE_INT32, 1, p.n_broken.data());
  for (int c = 0; c < 6; ++c) {
    const std::string suffix = std::string("_") + kComponents[c];
    put(("xdmf/stress" + suffix).c_str(), H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, 1,
        component_of(p.stress, n, c).data());
    put(("xdmf/strain" + suffix).c_str(), H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, 1,
        component_of(p.strain, n, c).data());
  }
  put("connectivity", H5T_STD_I64LE, H5T_NATIVE_INT64, 1, connectivity.data());
  file.scalar_attribute("time", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, &time);
  file.scalar_attribute("step", H5T_STD_I64LE, H5T_NATIVE_INT64, &step);
  file.scalar_attribute("n_particles", H5T_STD_I64LE, H5T_NATIVE_INT64, &rows.n_global);
  if (provenance) file.provenance(*provenance);
  file.close();
  file.verify_read_back();
}

}  // namespace

void keep_hdf5_files_at_exit() { h5::keep_files_at_exit(); }

bool hdf5_file_left_open() { return h5::file_left_open(); }

// ---- SnapshotWriter ----

SnapshotWriter::SnapshotWriter(MPI_Comm comm, std::string directory, const Provenance* provenance)
    : comm_(comm), directory_(std::move(directory)), provenance_(provenance) {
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
  if (!error.empty()) throw OutputError(error);
}

void SnapshotWriter::write(const ParticleStore& p, double time, std::int64_t step) {
  check_every_store(comm_, p);
  const Rows rows = place_rows(comm_, rank_, static_cast<std::int64_t>(p.n_owned));

  const std::string relative = "snapshots/" + snapshot_name(step);
  const fs::path final_path = fs::path(directory_) / relative;
  const fs::path tmp_path = fs::path(final_path.string() + ".tmp");
  try {
    write_snapshot_file(comm_, tmp_path, p, time, step, rows, provenance_);
  } catch (const OutputError&) {  // every rank: the file is closed on all of them
    std::error_code ec;
    if (rank_ == 0) fs::remove(tmp_path, ec);  // a full disk, say: no .tmp is left behind
    throw;
  }

  // Every rank has closed the file before it gets its final name.
  MPI_Barrier(comm_);
  std::vector<Entry> next = entries_;
  const auto same =
      std::find_if(next.begin(), next.end(), [&](const Entry& e) { return e.file == relative; });
  if (same != next.end()) {
    *same = {relative, time, rows.n_global};
  } else {
    next.push_back({relative, time, rows.n_global});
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
  if (!error.empty()) throw OutputError(error);
}

void SnapshotWriter::resume(std::int64_t max_step) {
  std::string error;
  if (rank_ == 0) {
    try {
      h5::QuietErrors quiet;
      std::vector<std::pair<std::int64_t, Entry>> found;
      const fs::path dir = fs::path(directory_) / "snapshots";
      for (const auto& item : fs::directory_iterator(dir)) {
        const std::string name = item.path().filename().string();
        long long step = -1;
        char tail[8] = {0};
        if (std::sscanf(name.c_str(), "snap_%lld.h%2s", &step, tail) != 2 ||
            std::string(tail) != "5" || name != snapshot_name(step))
          continue;  // not a snapshot (a .tmp left by a killed run, say)
        if (step > max_step) {
          fs::remove(item.path());
          continue;
        }
        const h5::Reader r(item.path().string());
        found.push_back(
            {step,
             {"snapshots/" + name, r.double_attribute("time"), r.int64_attribute("n_particles")}});
      }
      std::sort(found.begin(), found.end(),
                [](const auto& l, const auto& r) { return l.first < r.first; });
      entries_.clear();
      for (auto& f : found) entries_.push_back(std::move(f.second));
      write_xdmf(entries_);
    } catch (const std::exception& e) {
      error = std::string("cannot continue the snapshots of '") + directory_ + "': " + e.what();
    }
  }
  error = broadcast_error(comm_, std::move(error));
  if (!error.empty()) throw std::runtime_error(error);
}

void SnapshotWriter::write_xdmf(const std::vector<Entry>& entries) const {
  std::ostringstream x;
  x << "<?xml version=\"1.0\" ?>\n"
       "<!DOCTYPE Xdmf SYSTEM \"Xdmf.dtd\" []>\n"
       "<!-- ddem particles. Open with ParaView (Xdmf3 or legacy XDMF reader); draw the\n"
       "     particles as spheres with a Glyph filter (Sphere, Scale Array = radius, Scale\n"
       "     Factor = 2). HDF5 paths are relative to this file. Stress and strain are given one\n"
       "     scalar per component (stress_xx ... stress_xz, read from the snapshots' xdmf/\n"
       "     group), so that every reader names them right. -->\n"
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
      << "        <Time Value=\"" << exact_decimal(e.time) << "\"/>\n"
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
    for (const char* tensor : {"stress", "strain"}) {
      for (const char* c : kComponents) {
        const std::string label = std::string(tensor) + "_" + c;
        attribute(label.c_str(), "Scalar", "xdmf/" + label, "", "Float", 8);
      }
    }
    attribute("contacts", "Scalar", "contacts", "", "Int", 4);
    attribute("broken_bonds", "Scalar", "broken_bonds", "", "Int", 4);
    x << "      </Grid>\n";
  }
  x << "    </Grid>\n"
       "  </Domain>\n"
       "</Xdmf>\n";

  write_text_atomically(fs::path(directory_) / "particles.xdmf", x.str(), "XDMF index");
}

// ---- TimeSeriesWriter ----

TimeSeriesWriter::TimeSeriesWriter(MPI_Comm comm, const std::string& path,
                                   std::vector<std::string> columns)
    : TimeSeriesWriter(comm, path, std::move(columns), Continue{"", 0.0}) {}

TimeSeriesWriter::TimeSeriesWriter(MPI_Comm comm, const std::string& path,
                                   std::vector<std::string> columns, const Continue& resume)
    : comm_(comm), path_(path), n_columns_(columns.size()) {
  MPI_Comm_rank(comm, &rank_);
  if (columns.empty()) throw std::invalid_argument("TimeSeriesWriter '" + path + "': no columns");
  for (const std::string& c : columns) {
    if (c.empty() || c.find_first_of(",\"\r\n") != std::string::npos) {
      throw std::invalid_argument("TimeSeriesWriter '" + path + "': bad column name '" + c + "'");
    }
  }
  std::string header;
  for (std::size_t i = 0; i < columns.size(); ++i) header += (i ? "," : "") + columns[i];
  int error = 0;
  if (rank_ == 0) {
    // Rows of the run being continued, up to the resume point.
    std::string kept;
    const auto key = std::find(columns.begin(), columns.end(), resume.column);
    if (!resume.column.empty() && key != columns.end()) {
      std::ifstream in(path);
      std::string line;
      if (in && std::getline(in, line) && line == header) {
        const std::size_t col = static_cast<std::size_t>(key - columns.begin());
        while (std::getline(in, line)) {
          // A row cut short by a killed run has too few fields: it ends the kept part.
          if (static_cast<std::size_t>(std::count(line.begin(), line.end(), ',')) + 1 !=
              columns.size())
            break;
          std::size_t start = 0;
          for (std::size_t k = 0; k < col; ++k) start = line.find(',', start) + 1;
          char* end = nullptr;
          const double v = std::strtod(line.c_str() + start, &end);
          if (end == line.c_str() + start || v > resume.max_value) break;
          kept += line + '\n';
        }
      }
    }
    file_ = std::fopen(path.c_str(), "w");
    if (file_ == nullptr) {
      error = errno != 0 ? errno : EIO;
    } else if (std::fputs((header + '\n' + kept).c_str(), file_) < 0 || std::fflush(file_) != 0) {
      error = errno != 0 ? errno : EIO;
      std::fclose(file_);
      file_ = nullptr;
    }
  }
  MPI_Bcast(&error, 1, MPI_INT, 0, comm);
  if (error != 0) throw OutputError("cannot write '" + path + "': " + std::strerror(error));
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
  int error = 0;
  if (file_ != nullptr) {
    errno = 0;
    int status = 0;
    for (std::size_t i = 0; i < values.size() && status >= 0; ++i)
      status = std::fprintf(file_, i == 0 ? "%.10g" : ",%.10g", values[i]);
    if (status < 0 || std::fputc('\n', file_) == EOF || std::fflush(file_) != 0)
      error = errno != 0 ? errno : EIO;
  }
  // Rank 0's outcome, for every rank: a failed row ends the run on all of them together.
  MPI_Bcast(&error, 1, MPI_INT, 0, comm_);
  if (error != 0)
    throw OutputError("cannot write a row to '" + path_ + "': " + std::strerror(error));
}

}  // namespace ddem
