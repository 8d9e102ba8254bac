#pragma once
// HDF5 plumbing shared by the snapshot and checkpoint files (internal to the library; knows no
// physics): handles that close themselves, quiet error stacks turned into exceptions, a
// collective writer of row-distributed datasets and a serial reader that checks shapes.
#include <hdf5.h>
#include <mpi.h>

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace ddem {
struct Provenance;
}

namespace ddem::h5 {

/// Owns one HDF5 identifier and closes it with the matching H5?close on every path.
class Handle {
 public:
  using Closer = herr_t (*)(hid_t);
  Handle() = default;
  Handle(hid_t id, Closer closer) : id_(id), closer_(closer) {}
  Handle(Handle&& o) noexcept : id_(std::exchange(o.id_, H5I_INVALID_HID)), closer_(o.closer_) {}
  Handle& operator=(Handle&& o) noexcept {
    if (this != &o) {
      close();
      id_ = std::exchange(o.id_, H5I_INVALID_HID);
      closer_ = o.closer_;
    }
    return *this;
  }
  Handle(const Handle&) = delete;
  Handle& operator=(const Handle&) = delete;
  ~Handle() { close(); }

  hid_t get() const { return id_; }
  /// Closes now; the status matters for a file, whose close flushes the data.
  herr_t close() noexcept {
    herr_t status = 0;
    if (id_ >= 0) status = closer_(id_);
    id_ = H5I_INVALID_HID;
    return status;
  }
  /// Forgets the id without closing it (a file left open on purpose, see ParallelWriter).
  void abandon() noexcept { id_ = H5I_INVALID_HID; }

 private:
  hid_t id_ = H5I_INVALID_HID;
  Closer closer_ = nullptr;
};

/// Before any other HDF5 call: HDF5 does not close open files at exit (a file a failed
/// ParallelWriter left open would make the ranks wait for each other forever).
void keep_files_at_exit();

/// Whether a ParallelWriter of this process left a file open after a failed write.
bool file_left_open();

/// Turns HDF5's automatic error-stack printing off for a scope (failures become exceptions
/// carrying the stack's innermost message instead) and restores the caller's setting.
class QuietErrors {
 public:
  QuietErrors();
  ~QuietErrors();
  QuietErrors(const QuietErrors&) = delete;
  QuietErrors& operator=(const QuietErrors&) = delete;

 private:
  H5E_auto2_t func_ = nullptr;
  void* data_ = nullptr;
};

/// The innermost entry of the current HDF5 error stack (the actual cause), then clears it.
std::string take_error();

/// Dataset checksums, computable from slices: each row's bytes are hashed (splitmix64 rounds)
/// with its global row index as the key, and the row hashes are combined by XOR, so that ranks
/// holding any partition of the rows get the whole dataset's value by an XOR reduction, in any
/// order. `finish_checksum` folds in the total row count. A changed byte, a moved row or a
/// missing row changes the value (but for a 2^-64 chance).
std::uint64_t rows_checksum(std::uint64_t first_row, const void* data, std::size_t n_rows,
                            std::size_t row_bytes);
std::uint64_t finish_checksum(std::uint64_t xor_of_rows, std::uint64_t n_rows);

/// A reader's share of a dataset's rows: [n index / count, n (index + 1) / count) of its n.
struct Part {
  std::size_t index = 0, count = 1;
};
/// Rows of a dataset: its total, and the [begin, end) that were read.
struct Rows {
  std::size_t total = 0, begin = 0, end = 0;
  std::size_t size() const { return end - begin; }
};

/// One file open for a collective write. Every dataset is distributed by rows: each rank
/// contributes its own rows, stacked in rank order. A failure of a call that writes (file
/// creation, dataset and attribute creation and writes, the close) is agreed on by all ranks,
/// which throw OutputError with the same message (the lowest failing rank's, naming `label`,
/// the file and the system's reason, "No space left on device" say): one rank's full disk
/// cannot leave the others waiting in a collective call. After such a failure the file is left
/// open, never closed: the ranks' HDF5 states differ then, and a collective close would wait
/// forever (the caller removes the file; as HDF5 would still close it in MPI_Finalize, `ddem`
/// ends such a run with MPI_Abort after its message, see file_left_open). Other failures throw
/// std::runtime_error.
class ParallelWriter {
 public:
  ParallelWriter(MPI_Comm comm, std::string path, std::string label);

  /// Collective: dataset `name` of (sum of n_local) x cols elements (1-D if cols == 1) of
  /// `file_type`, this rank's rows from `data` (n_local x cols values of `mem_type`).
  /// Returns this rank's first row. `components`, if given, becomes a string attribute.
  std::int64_t dataset(const char* name, hid_t file_type, hid_t mem_type, std::size_t cols,
                       std::size_t n_local, const void* data, const char* components = nullptr);
  /// Collective: a scalar attribute of the root group (every rank passes the same value).
  void scalar_attribute(const char* name, hid_t file_type, hid_t mem_type, const void* value);
  /// Collective: a string attribute of the root group (same value on every rank).
  void string_attribute(const char* name, const std::string& value);
  /// Collective: the root attributes provenance_<key> of every entry of `p` (strings;
  /// provenance_ranks int64) and provenance_written_time (rank 0's clock now, UTC ISO 8601).
  void provenance(const Provenance& p);
  /// Collective: a 1-D byte dataset holding `text` (written by rank 0; for texts too long for an
  /// attribute).
  void text_dataset(const char* name, const std::string& text);
  /// Collective: closes the file (flushing it); failure throws.
  void close();
  /// From now on every dataset gets a uint64 attribute `checksum` (rows_checksum over all
  /// ranks' rows, finish_checksum), the value of its elements in memory type.
  void enable_checksums() { checksums_ = true; }
  /// Collective, after close(): the file read back (each rank an even share of every dataset
  /// written with a checksum) must give the checksums stored. Some MPI-IO layers lose a failed
  /// write: Open MPI 4.1's OMPIO, on 3 or more ranks and a full disk, reports success and
  /// leaves datasets missing. A file that does not read back as written throws OutputError on
  /// every rank, naming the file and the first dataset that differs (the caller removes it).
  void verify_read_back();

 private:
  /// "label 'file'" for messages; a .tmp file is named as the file it was to become.
  std::string named() const;
  [[noreturn]] void fail(const std::string& what) const;
  Handle check(hid_t id, Handle::Closer closer, const std::string& what) const;
  void check(herr_t status, const std::string& what) const;
  /// Collective: as check, but every rank learns whether any rank failed (see the class).
  Handle check_all(hid_t id, Handle::Closer closer, const std::string& what);
  void check_all(herr_t status, const std::string& what);
  void string_attribute_on(hid_t loc, const char* name, const std::string& value,
                           const std::string& owner);
  void scalar_attribute_on(hid_t loc, const char* name, hid_t file_type, hid_t mem_type,
                           const void* value, const std::string& owner);

  struct Written {
    std::string name;
    hid_t mem_type;
    std::size_t cols;
  };
  MPI_Comm comm_;
  int rank_ = 0;
  bool checksums_ = false;
  std::vector<Written> written_;  // datasets with a checksum, for verify_read_back
  std::string path_, label_;
  Handle file_, dxpl_, dcpl_, lcpl_;
};

/// A file opened read-only by one process. Every failure throws std::runtime_error with a
/// message naming the file and the dataset or attribute and what was expected.
class Reader {
 public:
  /// Throws if the file does not exist, is not HDF5, or is damaged (truncated files are
  /// detected by HDF5 at open).
  explicit Reader(const std::string& path);

  bool has(const char* name) const;
  bool has_attribute(const char* name) const;
  /// Reads a whole dataset of `expected_cols` columns (1: a 1-D dataset) as doubles, int64 or
  /// uint8; returns the row count through `rows`. Throws on a missing dataset, a wrong rank or
  /// column count, or a type that does not convert (strings, compounds).
  std::vector<double> doubles(const char* name, std::size_t expected_cols, std::size_t& rows) const;
  std::vector<std::int64_t> int64s(const char* name, std::size_t expected_cols,
                                   std::size_t& rows) const;
  std::vector<std::int32_t> int32s(const char* name, std::size_t expected_cols,
                                   std::size_t& rows) const;
  std::vector<std::uint8_t> uint8s(const char* name, std::size_t expected_cols,
                                   std::size_t& rows) const;
  std::string text(const char* name) const;  ///< a 1-D byte dataset written by text_dataset
  /// The same, only the rows of `part` (a hyperslab: the other rows are not read).
  std::vector<double> doubles(const char* name, std::size_t cols, Part part, Rows& rows) const;
  std::vector<std::int64_t> int64s(const char* name, std::size_t cols, Part part, Rows& rows) const;
  std::vector<std::int32_t> int32s(const char* name, std::size_t cols, Part part, Rows& rows) const;
  std::vector<std::uint8_t> uint8s(const char* name, std::size_t cols, Part part, Rows& rows) const;
  /// The `checksum` attribute of dataset `name` (ParallelWriter::enable_checksums).
  std::uint64_t checksum_of(const char* name) const;
  std::uint64_t uint64_attribute(const char* name) const;
  double double_attribute(const char* name) const;
  std::int64_t int64_attribute(const char* name) const;
  std::string string_attribute(const char* name) const;
  const std::string& path() const { return path_; }

 private:
  Handle open_dataset(const char* name, std::size_t expected_cols, std::size_t& rows,
                      H5T_class_t expected_class) const;
  template <class T>
  std::vector<T> read_part(const char* name, hid_t mem_type, H5T_class_t expected_class,
                           std::size_t expected_cols, Part part, Rows& rows) const;
  template <class T>
  std::vector<T> read_all(const char* name, hid_t mem_type, H5T_class_t expected_class,
                          std::size_t expected_cols, std::size_t& rows) const;
  Handle open_attribute(const char* name, H5T_class_t expected_class) const;
  [[noreturn]] void fail(const std::string& what) const;

  std::string path_;
  Handle file_;
};

}  // namespace ddem::h5
