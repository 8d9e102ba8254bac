#include "ddem/io/broken_bonds.hpp"

#include <hdf5.h>

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <system_error>
#include <utility>

#include "ddem/parallel/collective.hpp"
#include "io/hdf5_io.hpp"
#include "io/text_file.hpp"

namespace ddem {

namespace fs = std::filesystem;

namespace {

constexpr int kFields = 14;  // doubles per event on the wire (ids and step as their bits)

double bits_of(std::int64_t v) {
  double d;
  std::memcpy(&d, &v, sizeof d);
  return d;
}
std::int64_t int_of(double d) {
  std::int64_t v;
  std::memcpy(&v, &d, sizeof v);
  return v;
}

void pack(const BondBreak& e, double* o) {
  o[0] = bits_of(e.step), o[1] = e.time, o[2] = bits_of(e.id_a), o[3] = bits_of(e.id_b);
  o[4] = e.point.x, o[5] = e.point.y, o[6] = e.point.z;
  o[7] = e.normal.x, o[8] = e.normal.y, o[9] = e.normal.z;
  o[10] = e.normal_force, o[11] = e.shear_force, o[12] = e.mode, o[13] = 0;
}
BondBreak unpack(const double* o) {
  BondBreak e;
  e.step = int_of(o[0]), e.time = o[1], e.id_a = int_of(o[2]), e.id_b = int_of(o[3]);
  e.point = {o[4], o[5], o[6]};
  e.normal = {o[7], o[8], o[9]};
  e.normal_force = o[10], e.shear_force = o[11], e.mode = static_cast<std::int32_t>(o[12]);
  return e;
}

bool before(const BondBreak& l, const BondBreak& r) {
  if (l.step != r.step) return l.step < r.step;
  if (l.id_a != r.id_a) return l.id_a < r.id_a;
  return l.id_b < r.id_b;
}

/// The events as the file's columns, so that each dataset is written from one array.
struct EventColumns {
  std::vector<std::int64_t> step, id_a, id_b, connectivity;
  std::vector<double> time, fn, ft, point, normal;
  std::vector<std::int32_t> mode;
  explicit EventColumns(const std::vector<BondBreak>& events) {
    const std::size_t m = events.size();
    step.resize(m), id_a.resize(m), id_b.resize(m), connectivity.resize(m);
    time.resize(m), fn.resize(m), ft.resize(m), point.resize(3 * m), normal.resize(3 * m);
    mode.resize(m);
    for (std::size_t k = 0; k < m; ++k) {
      const BondBreak& e = events[k];
      step[k] = e.step, id_a[k] = e.id_a, id_b[k] = e.id_b;
      connectivity[k] = static_cast<std::int64_t>(k);
      time[k] = e.time, fn[k] = e.normal_force, ft[k] = e.shear_force, mode[k] = e.mode;
      for (int c = 0; c < 3; ++c) point[3 * k + c] = e.point[c], normal[3 * k + c] = e.normal[c];
    }
  }
};

/// The frames as columns: the file's frames/ datasets and the XDMF index both read them.
struct FrameColumns {
  std::vector<std::int64_t> step, count;
  std::vector<double> time;
};

/// The group of frame `step`'s datasets for ParaView: the first count rows of the table.
std::string frame_group(std::int64_t step) { return "xdmf/step_" + std::to_string(step); }

/// One frame's datasets for the XDMF index (its events as plain datasets of their own: neither
/// ParaView XDMF reader reads a HyperSlab of the table, nor only the first rows of a dataset).
void write_frame(h5::ParallelWriter& file, const EventColumns& e, std::int64_t step,
                 std::size_t c) {
  const std::string g = frame_group(step) + "/";
  const hid_t i64 = H5T_STD_I64LE, d64 = H5T_IEEE_F64LE;
  file.dataset((g + "connectivity").c_str(), i64, H5T_NATIVE_INT64, 1, c, e.connectivity.data());
  file.dataset((g + "point").c_str(), d64, H5T_NATIVE_DOUBLE, 3, c, e.point.data(), "x y z");
  file.dataset((g + "normal").c_str(), d64, H5T_NATIVE_DOUBLE, 3, c, e.normal.data(), "x y z");
  file.dataset((g + "normal_force").c_str(), d64, H5T_NATIVE_DOUBLE, 1, c, e.fn.data());
  file.dataset((g + "shear_force").c_str(), d64, H5T_NATIVE_DOUBLE, 1, c, e.ft.data());
  file.dataset((g + "mode").c_str(), H5T_STD_I32LE, H5T_NATIVE_INT32, 1, c, e.mode.data());
  file.dataset((g + "time").c_str(), d64, H5T_NATIVE_DOUBLE, 1, c, e.time.data());
}

/// Writes broken_bonds.h5's datasets and attributes to `tmp_path` (rank 0 alone, on
/// MPI_COMM_SELF), closed before it returns so that the caller may rename it.
void write_table(const fs::path& tmp_path, const EventColumns& e, const FrameColumns& fr,
                 const Provenance* provenance) {
  const std::size_t m = e.step.size(), nf = fr.step.size();
  h5::QuietErrors quiet;
  h5::ParallelWriter file(MPI_COMM_SELF, tmp_path.string(), "broken-bond file");
  const hid_t i64 = H5T_STD_I64LE, d64 = H5T_IEEE_F64LE;
  file.dataset("step", i64, H5T_NATIVE_INT64, 1, m, e.step.data());
  file.dataset("id_a", i64, H5T_NATIVE_INT64, 1, m, e.id_a.data());
  file.dataset("id_b", i64, H5T_NATIVE_INT64, 1, m, e.id_b.data());
  file.dataset("time", d64, H5T_NATIVE_DOUBLE, 1, m, e.time.data());
  file.dataset("point", d64, H5T_NATIVE_DOUBLE, 3, m, e.point.data(), "x y z");
  file.dataset("normal", d64, H5T_NATIVE_DOUBLE, 3, m, e.normal.data(), "x y z");
  file.dataset("normal_force", d64, H5T_NATIVE_DOUBLE, 1, m, e.fn.data());
  file.dataset("shear_force", d64, H5T_NATIVE_DOUBLE, 1, m, e.ft.data());
  file.dataset("mode", H5T_STD_I32LE, H5T_NATIVE_INT32, 1, m, e.mode.data());
  file.dataset("frames/step", i64, H5T_NATIVE_INT64, 1, nf, fr.step.data());
  file.dataset("frames/count", i64, H5T_NATIVE_INT64, 1, nf, fr.count.data());
  file.dataset("frames/time", d64, H5T_NATIVE_DOUBLE, 1, nf, fr.time.data());
  for (std::size_t k = 0; k < nf; ++k)
    write_frame(file, e, fr.step[k], static_cast<std::size_t>(fr.count[k]));
  const auto n_events = static_cast<std::int64_t>(m);
  file.scalar_attribute("n_events", i64, H5T_NATIVE_INT64, &n_events);
  file.string_attribute("mode_meaning", "1 tensile (normal strength), 2 shear, 3 both");
  if (provenance) file.provenance(*provenance);
  file.close();
}

/// One frame's grid of the XDMF index: its events as points with their attributes, read from
/// the frame's own datasets. A frame of no events is a grid of zero points (datasets of zero
/// rows): both readers open it, the legacy one logging that it read no data for that time.
void xdmf_frame(std::ostringstream& x, std::int64_t step, double time, const std::string& c) {
  const std::string g = frame_group(step) + "/";
  auto item = [&](const char* dataset, int cols, const char* type, int precision) {
    x << "          <DataItem Dimensions=\"" << c << (cols == 1 ? "" : " " + std::to_string(cols))
      << "\" NumberType=\"" << type << "\" Precision=\"" << precision
      << "\" Format=\"HDF\">broken_bonds.h5:/" << g << dataset << "</DataItem>\n";
  };
  auto attribute = [&](const char* name, const char* kind, int cols, const char* type,
                       int precision) {
    x << "        <Attribute Name=\"" << name << "\" AttributeType=\"" << kind
      << "\" Center=\"Node\">\n";
    item(name, cols, type, precision);
    x << "        </Attribute>\n";
  };
  x << "      <Grid Name=\"broken_" << step << "\" GridType=\"Uniform\">\n"
    << "        <Time Value=\"" << exact_decimal(time) << "\"/>\n"
    << "        <Topology TopologyType=\"Polyvertex\" NumberOfElements=\"" << c
    << "\" NodesPerElement=\"1\">\n";
  item("connectivity", 1, "Int", 8);
  x << "        </Topology>\n"
    << "        <Geometry GeometryType=\"XYZ\">\n";
  item("point", 3, "Float", 8);
  x << "        </Geometry>\n";
  attribute("mode", "Scalar", 1, "Int", 4);
  attribute("time", "Scalar", 1, "Float", 8);
  attribute("normal", "Vector", 3, "Float", 8);
  attribute("normal_force", "Scalar", 1, "Float", 8);
  attribute("shear_force", "Scalar", 1, "Float", 8);
  x << "      </Grid>\n";
}

/// The text of broken_bonds.xdmf: one grid per frame, empty frames included, frame k showing
/// the first count[k] events.
std::string xdmf_index(const FrameColumns& frames) {
  std::ostringstream x;
  x << "<?xml version=\"1.0\" ?>\n"
       "<!DOCTYPE Xdmf SYSTEM \"Xdmf.dtd\" []>\n"
       "<!-- ddem broken bonds: one point per broken bond at its contact point, growing with\n"
       "     time. Open with ParaView (Xdmf3 or legacy XDMF reader) next to particles.xdmf;\n"
       "     colour by mode (1 tensile, 2 shear, 3 both) or time. -->\n"
       "<Xdmf Version=\"3.0\">\n"
       "  <Domain>\n"
       "    <Grid Name=\"broken_bonds\" GridType=\"Collection\" CollectionType=\"Temporal\">\n";
  for (std::size_t k = 0; k < frames.step.size(); ++k)
    xdmf_frame(x, frames.step[k], frames.time[k], std::to_string(frames.count[k]));
  x << "    </Grid>\n  </Domain>\n</Xdmf>\n";
  return x.str();
}

}  // namespace

BrokenBondWriter::BrokenBondWriter(MPI_Comm comm, std::string directory,
                                   const Provenance* provenance)
    : comm_(comm), directory_(std::move(directory)), provenance_(provenance) {
  MPI_Comm_rank(comm_, &rank_);
}

void BrokenBondWriter::add(std::vector<BondBreak> events) {
  if (pending_.empty()) {
    pending_ = std::move(events);
  } else {
    pending_.insert(pending_.end(), events.begin(), events.end());
  }
}

void BrokenBondWriter::write(double time, std::int64_t step, bool new_frame) {
  int size = 1;
  MPI_Comm_size(comm_, &size);
  std::vector<double> mine(kFields * pending_.size());
  for (std::size_t k = 0; k < pending_.size(); ++k) pack(pending_[k], &mine[kFields * k]);
  pending_.clear();
  int n = static_cast<int>(mine.size());
  std::vector<int> counts(rank_ == 0 ? size : 0), displs(rank_ == 0 ? size : 0, 0);
  MPI_Gather(&n, 1, MPI_INT, counts.data(), 1, MPI_INT, 0, comm_);
  std::vector<double> all;
  if (rank_ == 0) {
    for (int r = 1; r < size; ++r) displs[r] = displs[r - 1] + counts[r - 1];
    all.resize(static_cast<std::size_t>(displs[size - 1] + counts[size - 1]));
  }
  MPI_Gatherv(mine.data(), n, MPI_DOUBLE, all.data(), counts.data(), displs.data(), MPI_DOUBLE, 0,
              comm_);
  std::string error;
  if (rank_ == 0) {
    std::vector<BondBreak> fresh;
    for (std::size_t k = 0; k + kFields <= all.size(); k += kFields)
      fresh.push_back(unpack(&all[k]));
    // Sorted by (step, ids): the same table on any number of ranks.
    std::sort(fresh.begin(), fresh.end(), before);
    const std::size_t old = events_.size();
    events_.insert(events_.end(), fresh.begin(), fresh.end());
    std::inplace_merge(events_.begin(), events_.begin() + static_cast<std::ptrdiff_t>(old),
                       events_.end(), before);
    const auto count = static_cast<std::int64_t>(events_.size());
    if (!frames_.empty() && frames_.back().step == step)
      frames_.back() = {step, time, count};
    else if (new_frame)
      frames_.push_back({step, time, count});
    try {
      write_files();
    } catch (const std::exception& e) {
      error = e.what();
    }
  }
  error = broadcast_error(comm_, std::move(error));
  if (!error.empty()) throw OutputError(error);
}

void BrokenBondWriter::write_files() const {
  const fs::path final_path = fs::path(directory_) / "broken_bonds.h5";
  const fs::path tmp_path = fs::path(final_path.string() + ".tmp");
  FrameColumns frames;
  for (const Frame& f : frames_) {
    frames.step.push_back(f.step), frames.count.push_back(f.count);
    frames.time.push_back(f.time);
  }
  std::error_code ec;
  try {
    write_table(tmp_path, EventColumns(events_), frames, provenance_);
  } catch (const std::exception&) {
    fs::remove(tmp_path, ec);  // a full disk, say: no .tmp is left behind
    throw;
  }
  fs::rename(tmp_path, final_path, ec);
  if (ec) {
    fs::remove(tmp_path, ec);
    throw OutputError("cannot rename '" + tmp_path.string() + "' to '" + final_path.string() +
                      "': " + ec.message());
  }
  write_text_atomically(fs::path(directory_) / "broken_bonds.xdmf", xdmf_index(frames),
                        "XDMF index");
}

void BrokenBondWriter::resume(std::int64_t max_step) {
  std::string error;
  if (rank_ == 0) {
    const fs::path path = fs::path(directory_) / "broken_bonds.h5";
    events_.clear();
    frames_.clear();
    if (fs::exists(path)) {
      try {
        h5::QuietErrors quiet;
        const h5::Reader r(path.string());
        std::size_t m = 0, rows = 0, nf = 0;
        const auto step = r.int64s("step", 1, m);
        const auto id_a = r.int64s("id_a", 1, rows);
        const auto id_b = r.int64s("id_b", 1, rows);
        const auto time = r.doubles("time", 1, rows);
        const auto point = r.doubles("point", 3, rows);
        const auto normal = r.doubles("normal", 3, rows);
        const auto fn = r.doubles("normal_force", 1, rows);
        const auto ft = r.doubles("shear_force", 1, rows);
        const auto mode = r.int32s("mode", 1, rows);
        if (rows != m) throw std::runtime_error("its datasets differ in length");
        for (std::size_t k = 0; k < m; ++k) {
          if (step[k] > max_step) continue;
          BondBreak e;
          e.step = step[k], e.time = time[k], e.id_a = id_a[k], e.id_b = id_b[k];
          e.point = {point[3 * k], point[3 * k + 1], point[3 * k + 2]};
          e.normal = {normal[3 * k], normal[3 * k + 1], normal[3 * k + 2]};
          e.normal_force = fn[k], e.shear_force = ft[k], e.mode = mode[k];
          events_.push_back(e);
        }
        const auto f_step = r.int64s("frames/step", 1, nf);
        const auto f_time = r.doubles("frames/time", 1, rows);
        const auto f_count = r.int64s("frames/count", 1, rows);
        for (std::size_t k = 0; k < nf; ++k)
          if (f_step[k] <= max_step) frames_.push_back({f_step[k], f_time[k], f_count[k]});
      } catch (const std::exception& e) {
        error = "cannot continue the broken-bond log '" + path.string() + "': " + e.what();
      }
    }
  }
  error = broadcast_error(comm_, std::move(error));
  if (!error.empty()) throw std::runtime_error(error);
}

}  // namespace ddem
