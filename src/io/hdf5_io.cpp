#include "io/hdf5_io.hpp"

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <stdexcept>
#include <system_error>

#include "ddem/io/provenance.hpp"
#include "ddem/io/scenario.hpp"
#include "ddem/parallel/collective.hpp"
#include "ddem/parallel/exchange.hpp"

namespace ddem::h5 {

QuietErrors::QuietErrors() {
  H5Eget_auto2(H5E_DEFAULT, &func_, &data_);
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
}

QuietErrors::~QuietErrors() { H5Eset_auto2(H5E_DEFAULT, func_, data_); }

std::string take_error() {
  std::string detail;
  auto innermost = [](unsigned n, const H5E_error2_t* e, void* out) -> herr_t {
    if (n == 0 && e->desc != nullptr) *static_cast<std::string*>(out) = e->desc;
    return 0;
  };
  H5Ewalk2(H5E_DEFAULT, H5E_WALK_UPWARD, innermost, &detail);
  H5Eclear2(H5E_DEFAULT);
  return detail;
}

// ---- checksums ----

namespace {

std::uint64_t mix64(std::uint64_t z) {  // the splitmix64 finaliser
  z += 0x9e3779b97f4a7c15ULL;
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

}  // namespace

std::uint64_t rows_checksum(std::uint64_t first_row, const void* data, std::size_t n_rows,
                            std::size_t row_bytes) {
  const auto* bytes = static_cast<const unsigned char*>(data);
  std::uint64_t out = 0;
  for (std::size_t r = 0; r < n_rows; ++r) {
    std::uint64_t h = mix64((first_row + r) ^ 0x243f6a8885a308d3ULL);
    const unsigned char* row = bytes + r * row_bytes;
    for (std::size_t at = 0; at < row_bytes; at += 8) {
      std::uint64_t word = 0;
      std::memcpy(&word, row + at, std::min<std::size_t>(8, row_bytes - at));
      h = mix64(h ^ word);
    }
    out ^= h;
  }
  return out;
}

std::uint64_t finish_checksum(std::uint64_t xor_of_rows, std::uint64_t n_rows) {
  return xor_of_rows ^ mix64(~n_rows);
}

// ---- ParallelWriter ----

ParallelWriter::ParallelWriter(MPI_Comm comm, std::string path, std::string label)
    : comm_(comm), path_(std::move(path)), label_(std::move(label)) {
  MPI_Comm_rank(comm_, &rank_);
  Handle fapl = check(H5Pcreate(H5P_FILE_ACCESS), H5Pclose, "create a file access list");
  check(H5Pset_fapl_mpio(fapl.get(), comm_, MPI_INFO_NULL), "select the MPI-IO driver");
  // Metadata written once by one rank rather than by all.
  check(H5Pset_coll_metadata_write(fapl.get(), true), "enable collective metadata writes");
  errno = 0;
  file_ = check_all(H5Fcreate(path_.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, fapl.get()), H5Fclose,
                    "create the file");
  dxpl_ = check(H5Pcreate(H5P_DATASET_XFER), H5Pclose, "create a transfer list");
  check(H5Pset_dxpl_mpio(dxpl_.get(), H5FD_MPIO_COLLECTIVE), "select collective transfers");
  dcpl_ = check(H5Pcreate(H5P_DATASET_CREATE), H5Pclose, "create a dataset creation list");
  // Every element is written right away; a fill pass would write each dataset twice.
  check(H5Pset_fill_time(dcpl_.get(), H5D_FILL_TIME_NEVER), "disable fill values");
  // Dataset names may contain groups ("particles/x"), created on first use.
  lcpl_ = check(H5Pcreate(H5P_LINK_CREATE), H5Pclose, "create a link creation list");
  check(H5Pset_create_intermediate_group(lcpl_.get(), 1), "enable intermediate groups");
}

std::int64_t ParallelWriter::dataset(const char* name, hid_t file_type, hid_t mem_type,
                                     std::size_t cols, std::size_t n_local, const void* data,
                                     const char* components) {
  const std::string what = std::string("dataset '") + name + "'";
  const auto local = static_cast<std::int64_t>(n_local);
  std::int64_t offset = 0, n_global = 0;
  MPI_Exscan(&local, &offset, 1, MPI_INT64_T, MPI_SUM, comm_);
  if (rank_ == 0) offset = 0;  // MPI_Exscan leaves rank 0's result undefined
  MPI_Allreduce(&local, &n_global, 1, MPI_INT64_T, MPI_SUM, comm_);

  const int rank = cols == 1 ? 1 : 2;
  const hsize_t file_dims[2] = {static_cast<hsize_t>(n_global), cols};
  Handle file_space = check(H5Screate_simple(rank, file_dims, nullptr), H5Sclose,
                            "create the file dataspace of " + what);
  errno = 0;
  Handle dset = check_all(H5Dcreate2(file_.get(), name, file_type, file_space.get(), lcpl_.get(),
                                     dcpl_.get(), H5P_DEFAULT),
                          H5Dclose, "create " + what);
  // A rank without rows still takes part, with empty selections (a 0-row dataspace is not a
  // valid memory space in every HDF5 version, so it gets one row and selects none).
  const hsize_t mem_dims[2] = {std::max<hsize_t>(n_local, 1), cols};
  Handle mem_space = check(H5Screate_simple(rank, mem_dims, nullptr), H5Sclose,
                           "create the memory dataspace of " + what);
  if (n_local > 0) {
    const hsize_t start[2] = {static_cast<hsize_t>(offset), 0};
    const hsize_t count[2] = {n_local, cols};
    check(H5Sselect_hyperslab(file_space.get(), H5S_SELECT_SET, start, nullptr, count, nullptr),
          "select this rank's rows of " + what);
  } else {
    check(H5Sselect_none(file_space.get()), "select no rows of " + what);
    check(H5Sselect_none(mem_space.get()), "select no rows of " + what);
  }
  // An empty dataset has no storage to write to (HDF5 reports an address overflow); every
  // rank knows the global count, so all skip the collective write together.
  if (n_global > 0) {
    const double dummy = 0;  // some HDF5 versions reject a null buffer even for no elements
    errno = 0;
    check_all(H5Dwrite(dset.get(), mem_type, mem_space.get(), file_space.get(), dxpl_.get(),
                       data != nullptr && n_local > 0 ? data : &dummy),
              "write " + what);
  }
  if (components != nullptr) string_attribute_on(dset.get(), "components", components, what);
  if (checksums_) {
    const std::size_t row_bytes = cols * H5Tget_size(mem_type);
    std::uint64_t sum = rows_checksum(static_cast<std::uint64_t>(offset), data, n_local, row_bytes);
    MPI_Allreduce(MPI_IN_PLACE, &sum, 1, MPI_UINT64_T, MPI_BXOR, comm_);
    sum = finish_checksum(sum, static_cast<std::uint64_t>(n_global));
    scalar_attribute_on(dset.get(), "checksum", H5T_STD_U64LE, H5T_NATIVE_UINT64, &sum, what);
    written_.push_back({name, mem_type, cols});
  }
  return offset;
}

void ParallelWriter::verify_read_back() {
  int size = 1;
  MPI_Comm_size(comm_, &size);
  const Part part{static_cast<std::size_t>(rank_), static_cast<std::size_t>(size)};
  std::vector<std::uint64_t> sums(written_.size(), 0), stored(written_.size(), 0),
      total(written_.size(), 0);
  std::string error;
  try {
    const QuietErrors quiet;
    const Reader in(path_);
    for (std::size_t d = 0; d < written_.size(); ++d) {
      const Written& w = written_[d];
      Rows rows;
      const auto sum_of = [&](const auto& values) {
        sums[d] = rows_checksum(rows.begin, values.data(), rows.size(), w.cols * sizeof(values[0]));
      };
      if (H5Tequal(w.mem_type, H5T_NATIVE_DOUBLE) > 0)
        sum_of(in.doubles(w.name.c_str(), w.cols, part, rows));
      else if (H5Tequal(w.mem_type, H5T_NATIVE_INT64) > 0)
        sum_of(in.int64s(w.name.c_str(), w.cols, part, rows));
      else if (H5Tequal(w.mem_type, H5T_NATIVE_INT32) > 0)
        sum_of(in.int32s(w.name.c_str(), w.cols, part, rows));
      else if (H5Tequal(w.mem_type, H5T_NATIVE_UINT8) > 0 ||
               H5Tequal(w.mem_type, H5T_NATIVE_UCHAR) > 0)
        sum_of(in.uint8s(w.name.c_str(), w.cols, part, rows));
      else
        throw std::runtime_error("dataset '" + w.name + "': no read-back for its element type");
      stored[d] = in.checksum_of(w.name.c_str());
      total[d] = rows.total;
    }
  } catch (const std::exception& e) {
    error = e.what();
  }
  error = first_error(comm_, error);  // the lowest failing rank's message, on every rank
  if (error.empty()) {
    MPI_Allreduce(MPI_IN_PLACE, sums.data(), static_cast<int>(sums.size()), MPI_UINT64_T, MPI_BXOR,
                  comm_);
    for (std::size_t d = 0; d < written_.size() && error.empty(); ++d)
      if (finish_checksum(sums[d], total[d]) != stored[d])
        error = "dataset '" + written_[d].name + "' reads back differently";
  }
  if (error.empty()) return;
  throw OutputError(named() +
                    ": written without an error reported, but it does not read back "
                    "as written (" +
                    error + "): a write failed unnoticed, a full disk say");
}

void ParallelWriter::scalar_attribute(const char* name, hid_t file_type, hid_t mem_type,
                                      const void* value) {
  scalar_attribute_on(file_.get(), name, file_type, mem_type, value, "the file");
}

void ParallelWriter::scalar_attribute_on(hid_t loc, const char* name, hid_t file_type,
                                         hid_t mem_type, const void* value,
                                         const std::string& owner) {
  const std::string what = std::string("attribute '") + name + "' of " + owner;
  Handle space = check(H5Screate(H5S_SCALAR), H5Sclose, "create the dataspace of " + what);
  errno = 0;
  Handle attr = check_all(H5Acreate2(loc, name, file_type, space.get(), H5P_DEFAULT, H5P_DEFAULT),
                          H5Aclose, "create " + what);
  check_all(H5Awrite(attr.get(), mem_type, value), "write " + what);
}

void ParallelWriter::string_attribute(const char* name, const std::string& value) {
  string_attribute_on(file_.get(), name, value, "the file");
}

void ParallelWriter::provenance(const Provenance& p) {
  for (const auto& [key, value] : p.entries()) {
    const std::string name = "provenance_" + key;
    if (key == "ranks") {
      const std::int64_t ranks = p.ranks;
      scalar_attribute(name.c_str(), H5T_STD_I64LE, H5T_NATIVE_INT64, &ranks);
    } else {
      string_attribute(name.c_str(), value);
    }
  }
  std::vector<char> now;
  if (rank_ == 0) {
    const std::string t = utc_now();
    now.assign(t.begin(), t.end());
  }
  broadcast_from_root(comm_, now);
  string_attribute("provenance_written_time", std::string(now.begin(), now.end()));
}

void ParallelWriter::text_dataset(const char* name, const std::string& text) {
  dataset(name, H5T_NATIVE_UCHAR, H5T_NATIVE_UCHAR, 1, rank_ == 0 ? text.size() : 0, text.data());
}

void ParallelWriter::close() {
  lcpl_.close();
  dcpl_.close();
  dxpl_.close();
  errno = 0;
  check_all(file_.close(), "close (flush) the file");
}

void ParallelWriter::string_attribute_on(hid_t loc, const char* name, const std::string& value,
                                         const std::string& owner) {
  const std::string what = std::string("attribute '") + name + "' of " + owner;
  Handle type = check(H5Tcopy(H5T_C_S1), H5Tclose, "copy the string type of " + what);
  check(H5Tset_size(type.get(), std::max<std::size_t>(value.size(), 1)),
        "size the string type of " + what);
  Handle space = check(H5Screate(H5S_SCALAR), H5Sclose, "create the dataspace of " + what);
  errno = 0;
  Handle attr = check_all(H5Acreate2(loc, name, type.get(), space.get(), H5P_DEFAULT, H5P_DEFAULT),
                          H5Aclose, "create " + what);
  const std::string padded = value.empty() ? std::string(1, '\0') : value;
  check_all(H5Awrite(attr.get(), type.get(), padded.data()), "write " + what);
}

std::string ParallelWriter::named() const {
  // A file written under a temporary name (x.tmp, renamed once complete) is named as the file
  // it was to become: the .tmp is removed by the caller after a failure.
  const std::string suffix = ".tmp";
  const bool tmp = path_.size() > suffix.size() && path_.ends_with(suffix);
  return label_ + " '" + (tmp ? path_.substr(0, path_.size() - suffix.size()) : path_) + "'" +
         (tmp ? " (its temporary copy removed)" : "");
}

void ParallelWriter::fail(const std::string& what) const {
  const std::string detail = take_error();
  throw std::runtime_error(named() + ": failed to " + what +
                           (detail.empty() ? "" : " (" + detail + ")"));
}

Handle ParallelWriter::check(hid_t id, Handle::Closer closer, const std::string& what) const {
  if (id < 0) fail(what);
  return Handle(id, closer);
}

void ParallelWriter::check(herr_t status, const std::string& what) const {
  if (status < 0) fail(what);
}

namespace {

/// The system's reason for a failed write, if errno holds one that a write can cause.
std::string write_errno_text(int err) {
  switch (err) {
    case ENOSPC:
    case EFBIG:
    case EDQUOT:
    case EIO:
    case EROFS:
    case EACCES:
      return std::strerror(err);
    default:
      return {};
  }
}

}  // namespace

namespace {
bool g_file_left_open = false;
}  // namespace

void keep_files_at_exit() { H5dont_atexit(); }

bool file_left_open() { return g_file_left_open; }

void ParallelWriter::check_all(herr_t status, const std::string& what) {
  const int err = errno;  // before any other call can change it
  std::string message;
  if (status < 0) {
    const std::string detail = take_error(), reason = write_errno_text(err);
    message = named() + ": failed to " + what + (reason.empty() ? "" : ": " + reason) +
              (detail.empty() ? "" : " (" + detail + ")");
  }
  // One reduction when all went well; the lowest failing rank's message otherwise.
  if (std::string first = first_error(comm_, message); !first.empty()) {
    if (file_.get() >= 0) {  // a collective close would wait forever: the ranks' states differ
      file_.abandon();
      g_file_left_open = true;
    }
    throw OutputError(first);
  }
}

Handle ParallelWriter::check_all(hid_t id, Handle::Closer closer, const std::string& what) {
  Handle h(id, closer);  // closed if another rank failed (an invalid id is never closed)
  check_all(static_cast<herr_t>(id < 0 ? -1 : 0), what);
  return h;
}

// ---- Reader ----

Reader::Reader(const std::string& path) : path_(path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec))
    throw std::runtime_error("'" + path + "' does not exist or is not a regular file");
  if (H5Fis_hdf5(path.c_str()) <= 0) {
    H5Eclear2(H5E_DEFAULT);
    throw std::runtime_error("'" + path + "' is not an HDF5 file (or its superblock is damaged)");
  }
  const hid_t id = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  if (id < 0) {
    const std::string detail = take_error();
    throw std::runtime_error("'" + path +
                             "': HDF5 cannot open it, the file is truncated or damaged" +
                             (detail.empty() ? "" : " (" + detail + ")"));
  }
  file_ = Handle(id, H5Fclose);
}

void Reader::fail(const std::string& what) const {
  const std::string detail = take_error();
  throw std::runtime_error("'" + path_ + "': " + what +
                           (detail.empty() ? "" : " (" + detail + ")"));
}

bool Reader::has(const char* name) const {
  const htri_t e = H5Lexists(file_.get(), name, H5P_DEFAULT);
  H5Eclear2(H5E_DEFAULT);
  return e > 0;
}

bool Reader::has_attribute(const char* name) const {
  const htri_t e = H5Aexists(file_.get(), name);
  H5Eclear2(H5E_DEFAULT);
  return e > 0;
}

Handle Reader::open_dataset(const char* name, std::size_t expected_cols, std::size_t& rows,
                            H5T_class_t expected_class) const {
  const std::string what = std::string("dataset '") + name + "'";
  if (!has(name)) fail("missing " + what);
  const hid_t id = H5Dopen2(file_.get(), name, H5P_DEFAULT);
  if (id < 0) fail("cannot open " + what);
  Handle dset(id, H5Dclose);
  Handle type(H5Dget_type(dset.get()), H5Tclose);
  if (type.get() < 0 || H5Tget_class(type.get()) != expected_class)
    fail(what + ": expected " +
         std::string(expected_class == H5T_FLOAT ? "floating-point" : "integer") + " values");
  Handle space(H5Dget_space(dset.get()), H5Sclose);
  const int ndims = space.get() < 0 ? -1 : H5Sget_simple_extent_ndims(space.get());
  hsize_t dims[2] = {0, 0};
  const int want = expected_cols == 1 ? 1 : 2;
  if (ndims != want || H5Sget_simple_extent_dims(space.get(), dims, nullptr) < 0 ||
      (want == 2 && dims[1] != expected_cols))
    fail(what + ": expected " +
         (want == 1 ? std::string("a 1-D dataset")
                    : "an N x " + std::to_string(expected_cols) + " dataset") +
         ", got " + std::to_string(ndims) + " dimension(s)" +
         (ndims == 2 ? " of width " + std::to_string(dims[1]) : ""));
  rows = static_cast<std::size_t>(dims[0]);
  return dset;
}

template <class T>
std::vector<T> Reader::read_all(const char* name, hid_t mem_type, H5T_class_t expected_class,
                                std::size_t expected_cols, std::size_t& rows) const {
  Handle dset = open_dataset(name, expected_cols, rows, expected_class);
  std::vector<T> out(rows * expected_cols);
  if (!out.empty() && H5Dread(dset.get(), mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, out.data()) < 0)
    fail(std::string("cannot read dataset '") + name + "' (truncated or damaged file)");
  return out;
}

template <class T>
std::vector<T> Reader::read_part(const char* name, hid_t mem_type, H5T_class_t expected_class,
                                 std::size_t expected_cols, Part part, Rows& rows) const {
  Handle dset = open_dataset(name, expected_cols, rows.total, expected_class);
  rows.begin = rows.total * part.index / part.count;
  rows.end = rows.total * (part.index + 1) / part.count;
  std::vector<T> out(rows.size() * expected_cols);
  if (out.empty()) return out;
  const int rank = expected_cols == 1 ? 1 : 2;
  Handle file_space(H5Dget_space(dset.get()), H5Sclose);
  const hsize_t start[2] = {rows.begin, 0}, count[2] = {rows.size(), expected_cols};
  Handle mem_space(H5Screate_simple(rank, count, nullptr), H5Sclose);
  if (file_space.get() < 0 || mem_space.get() < 0 ||
      H5Sselect_hyperslab(file_space.get(), H5S_SELECT_SET, start, nullptr, count, nullptr) < 0 ||
      H5Dread(dset.get(), mem_type, mem_space.get(), file_space.get(), H5P_DEFAULT, out.data()) < 0)
    fail(std::string("cannot read rows ") + std::to_string(rows.begin) + ".." +
         std::to_string(rows.end - 1) + " of dataset '" + name + "' (truncated or damaged file)");
  return out;
}

std::vector<double> Reader::doubles(const char* name, std::size_t cols, Part part,
                                    Rows& rows) const {
  return read_part<double>(name, H5T_NATIVE_DOUBLE, H5T_FLOAT, cols, part, rows);
}
std::vector<std::int64_t> Reader::int64s(const char* name, std::size_t cols, Part part,
                                         Rows& rows) const {
  return read_part<std::int64_t>(name, H5T_NATIVE_INT64, H5T_INTEGER, cols, part, rows);
}
std::vector<std::int32_t> Reader::int32s(const char* name, std::size_t cols, Part part,
                                         Rows& rows) const {
  return read_part<std::int32_t>(name, H5T_NATIVE_INT32, H5T_INTEGER, cols, part, rows);
}
std::vector<std::uint8_t> Reader::uint8s(const char* name, std::size_t cols, Part part,
                                         Rows& rows) const {
  return read_part<std::uint8_t>(name, H5T_NATIVE_UINT8, H5T_INTEGER, cols, part, rows);
}

std::uint64_t Reader::checksum_of(const char* name) const {
  const std::string what = std::string("dataset '") + name + "'";
  if (!has(name)) fail("missing " + what);
  Handle dset(H5Dopen2(file_.get(), name, H5P_DEFAULT), H5Dclose);
  if (dset.get() < 0) fail("cannot open " + what);
  if (H5Aexists(dset.get(), "checksum") <= 0) {
    H5Eclear2(H5E_DEFAULT);
    fail(what + " has no attribute 'checksum' (the file is damaged or was edited)");
  }
  Handle attr(H5Aopen(dset.get(), "checksum", H5P_DEFAULT), H5Aclose);
  std::uint64_t v = 0;
  if (attr.get() < 0 || H5Aread(attr.get(), H5T_NATIVE_UINT64, &v) < 0)
    fail("cannot read the attribute 'checksum' of " + what);
  return v;
}

std::uint64_t Reader::uint64_attribute(const char* name) const {
  Handle attr = open_attribute(name, H5T_INTEGER);
  std::uint64_t v = 0;
  if (H5Aread(attr.get(), H5T_NATIVE_UINT64, &v) < 0)
    fail(std::string("cannot read attribute '") + name + "'");
  return v;
}

std::vector<double> Reader::doubles(const char* name, std::size_t cols, std::size_t& rows) const {
  return read_all<double>(name, H5T_NATIVE_DOUBLE, H5T_FLOAT, cols, rows);
}
std::vector<std::int64_t> Reader::int64s(const char* name, std::size_t cols,
                                         std::size_t& rows) const {
  return read_all<std::int64_t>(name, H5T_NATIVE_INT64, H5T_INTEGER, cols, rows);
}
std::vector<std::int32_t> Reader::int32s(const char* name, std::size_t cols,
                                         std::size_t& rows) const {
  return read_all<std::int32_t>(name, H5T_NATIVE_INT32, H5T_INTEGER, cols, rows);
}
std::vector<std::uint8_t> Reader::uint8s(const char* name, std::size_t cols,
                                         std::size_t& rows) const {
  return read_all<std::uint8_t>(name, H5T_NATIVE_UINT8, H5T_INTEGER, cols, rows);
}

std::string Reader::text(const char* name) const {
  std::size_t rows = 0;
  const std::vector<std::uint8_t> bytes = uint8s(name, 1, rows);
  return std::string(bytes.begin(), bytes.end());
}

Handle Reader::open_attribute(const char* name, H5T_class_t expected_class) const {
  const std::string what = std::string("attribute '") + name + "'";
  if (!has_attribute(name)) fail("missing " + what);
  Handle attr(H5Aopen(file_.get(), name, H5P_DEFAULT), H5Aclose);
  if (attr.get() < 0) fail("cannot open " + what);
  Handle type(H5Aget_type(attr.get()), H5Tclose);
  if (type.get() < 0 || H5Tget_class(type.get()) != expected_class)
    fail(what + " has an unexpected type");
  return attr;
}

double Reader::double_attribute(const char* name) const {
  Handle attr = open_attribute(name, H5T_FLOAT);
  double v = 0;
  if (H5Aread(attr.get(), H5T_NATIVE_DOUBLE, &v) < 0)
    fail(std::string("cannot read attribute '") + name + "'");
  return v;
}

std::int64_t Reader::int64_attribute(const char* name) const {
  Handle attr = open_attribute(name, H5T_INTEGER);
  std::int64_t v = 0;
  if (H5Aread(attr.get(), H5T_NATIVE_INT64, &v) < 0)
    fail(std::string("cannot read attribute '") + name + "'");
  return v;
}

std::string Reader::string_attribute(const char* name) const {
  Handle attr = open_attribute(name, H5T_STRING);
  Handle type(H5Aget_type(attr.get()), H5Tclose);
  if (H5Tis_variable_str(type.get()) > 0)
    fail(std::string("attribute '") + name + "' is a variable-length string");
  const std::size_t size = H5Tget_size(type.get());
  std::string v(size, '\0');
  if (size == 0 || H5Aread(attr.get(), type.get(), v.data()) < 0)
    fail(std::string("cannot read attribute '") + name + "'");
  v.resize(v.find('\0') == std::string::npos ? v.size() : v.find('\0'));
  return v;
}

}  // namespace ddem::h5
