// ParallelWriter::verify_read_back (src/io/hdf5_io.hpp): a file written in parallel is read back
// by all ranks, each an even share of every dataset, and compared with the checksums stored at
// the write. An intact file passes; a file whose data changed after the write, or that lost a
// dataset (what an MPI-IO layer that swallows a failed write leaves behind), throws OutputError
// on every rank with the same message, naming the file and the dataset.
#include <gtest/gtest.h>
#include <hdf5.h>
#include <mpi.h>

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "ddem/io/scenario.hpp"
#include "io/hdf5_io.hpp"
#include "mpi_support.hpp"
#include "test_paths.hpp"

namespace {

using ddem::test::rank_of;
using ddem::test::size_of;

// Rows per rank differ (rank r holds r + 2), so that the writer's split is not the reader's.
struct Data {
  std::vector<double> position;
  std::vector<std::int64_t> id;
  std::vector<std::int32_t> count;
  std::vector<std::uint8_t> flag;
  Data() {
    const int r = rank_of();
    const std::size_t n = static_cast<std::size_t>(r) + 2;
    for (std::size_t i = 0; i < n; ++i) {
      for (int k = 0; k < 3; ++k) position.push_back(0.25 * r + 1e-3 * static_cast<double>(i) + k);
      id.push_back(100 * r + static_cast<std::int64_t>(i));
      count.push_back(static_cast<std::int32_t>(7 * r + i));
      flag.push_back(static_cast<std::uint8_t>((r + i) % 2));
    }
  }
};

// Writes the four datasets with checksums and closes the file.
void write_into(ddem::h5::ParallelWriter& w, const Data& d) {
  w.enable_checksums();
  w.dataset("position", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, 3, d.id.size(), d.position.data());
  w.dataset("group/id", H5T_STD_I64LE, H5T_NATIVE_INT64, 1, d.id.size(), d.id.data());
  w.dataset("count", H5T_STD_I32LE, H5T_NATIVE_INT32, 1, d.count.size(), d.count.data());
  w.dataset("flag", H5T_STD_U8LE, H5T_NATIVE_UINT8, 1, d.flag.size(), d.flag.data());
  w.close();
}

// Every rank's string, on every rank.
std::vector<std::string> all_gather_strings(const std::string& mine) {
  const int size = size_of();
  int length = static_cast<int>(mine.size());
  std::vector<int> lengths(static_cast<std::size_t>(size)), offsets(static_cast<std::size_t>(size));
  MPI_Allgather(&length, 1, MPI_INT, lengths.data(), 1, MPI_INT, MPI_COMM_WORLD);
  int total = 0;
  for (int r = 0; r < size; ++r) offsets[r] = total, total += lengths[r];
  std::string all(static_cast<std::size_t>(total), '\0');
  MPI_Allgatherv(mine.data(), length, MPI_CHAR, all.data(), lengths.data(), offsets.data(),
                 MPI_CHAR, MPI_COMM_WORLD);
  std::vector<std::string> out;
  for (int r = 0; r < size; ++r) out.push_back(all.substr(offsets[r], lengths[r]));
  return out;
}

// The message every rank threw (empty if it threw nothing), checked to be the same on all.
std::string verify_message(ddem::h5::ParallelWriter& w) {
  std::string message;
  try {
    w.verify_read_back();
  } catch (const ddem::OutputError& e) {
    message = e.what();
  }
  const std::vector<std::string> all = all_gather_strings(message);
  for (const std::string& m : all) EXPECT_EQ(m, message);
  return message;
}

TEST(ParallelWriterReadBack, AnIntactFileReadsBackAsWritten) {
  const std::string path = ddem::test::scratch_dir("hdf5_read_back_intact") + "/f.h5";
  ddem::h5::ParallelWriter w(MPI_COMM_WORLD, path, "test file");
  write_into(w, Data{});
  EXPECT_EQ(verify_message(w), "");
}

TEST(ParallelWriterReadBack, AChangedValueIsFoundOnEveryRank) {
  const std::string path = ddem::test::scratch_dir("hdf5_read_back_changed") + "/f.h5";
  ddem::h5::ParallelWriter w(MPI_COMM_WORLD, path, "test file");
  write_into(w, Data{});
  if (rank_of() == 0) {  // one element of the last rank's rows changed behind the writer
    const hid_t file = H5Fopen(path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
    ASSERT_GE(file, 0);
    const hid_t dset = H5Dopen2(file, "count", H5P_DEFAULT);
    const hid_t space = H5Dget_space(dset);
    const hsize_t last = static_cast<hsize_t>(H5Sget_simple_extent_npoints(space)) - 1;
    H5Sselect_elements(space, H5S_SELECT_SET, 1, &last);
    const hsize_t one = 1;
    const hid_t mem = H5Screate_simple(1, &one, nullptr);
    const std::int32_t changed = -1;
    EXPECT_GE(H5Dwrite(dset, H5T_NATIVE_INT32, mem, space, H5P_DEFAULT, &changed), 0);
    H5Sclose(mem), H5Sclose(space), H5Dclose(dset), H5Fclose(file);
  }
  MPI_Barrier(MPI_COMM_WORLD);
  const std::string m = verify_message(w);
  EXPECT_NE(m.find("test file '" + path + "'"), std::string::npos) << m;
  EXPECT_NE(m.find("dataset 'count' reads back differently"), std::string::npos) << m;
}

TEST(ParallelWriterReadBack, AMissingDatasetIsFoundOnEveryRank) {
  const std::string path = ddem::test::scratch_dir("hdf5_read_back_missing") + "/f.h5";
  ddem::h5::ParallelWriter w(MPI_COMM_WORLD, path, "test file");
  write_into(w, Data{});
  if (rank_of() == 0) {
    const hid_t file = H5Fopen(path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
    ASSERT_GE(file, 0);
    EXPECT_GE(H5Ldelete(file, "flag", H5P_DEFAULT), 0);
    H5Fclose(file);
  }
  MPI_Barrier(MPI_COMM_WORLD);
  const std::string m = verify_message(w);
  EXPECT_NE(m.find("does not read back as written"), std::string::npos) << m;
  EXPECT_NE(m.find("'flag'"), std::string::npos) << m;
}

}  // namespace
