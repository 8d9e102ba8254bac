#pragma once
// The rows of an HDF5 dataset keyed by particle id, as raw bytes: files written on different
// rank counts, or by different runs, compare bit for bit whatever their row order.
#include <gtest/gtest.h>
#include <hdf5.h>

#include <cstring>
#include <map>
#include <string>
#include <vector>

namespace ddem::test {

/// Raw bytes of each row of dataset `group + name` of `file`, keyed by the ids of the dataset
/// `group + "id"` (int64, one per row). group: "" for a snapshot, "particles/" for a checkpoint.
inline std::map<long long, std::vector<unsigned char>> rows_by_id(const std::string& file,
                                                                  const std::string& group,
                                                                  const std::string& name) {
  const hid_t f = H5Fopen(file.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  EXPECT_GE(f, 0) << file;
  auto read = [&](const std::string& dataset, std::vector<unsigned char>& bytes) {
    const hid_t d = H5Dopen2(f, dataset.c_str(), H5P_DEFAULT);
    EXPECT_GE(d, 0) << dataset << " in " << file;
    const hid_t space = H5Dget_space(d), type = H5Dget_type(d);
    hsize_t dims[2] = {0, 1};
    const int rank = H5Sget_simple_extent_dims(space, dims, nullptr);
    bytes.resize(dims[0] * (rank == 2 ? dims[1] : 1) * H5Tget_size(type));
    H5Dread(d, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, bytes.data());
    H5Tclose(type);
    H5Sclose(space);
    H5Dclose(d);
    return dims[0];
  };
  std::vector<unsigned char> ids, data;
  const hsize_t n = read(group + "id", ids), m = read(group + name, data);
  H5Fclose(f);
  EXPECT_EQ(n, m) << name << " in " << file;
  std::map<long long, std::vector<unsigned char>> out;
  const std::size_t row = n ? data.size() / n : 0;
  for (hsize_t k = 0; k < n && k < m; ++k) {
    long long g;
    std::memcpy(&g, ids.data() + k * sizeof g, sizeof g);
    out[g].assign(data.begin() + static_cast<std::ptrdiff_t>(k * row),
                  data.begin() + static_cast<std::ptrdiff_t>((k + 1) * row));
  }
  return out;
}

}  // namespace ddem::test
