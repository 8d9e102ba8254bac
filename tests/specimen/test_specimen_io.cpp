// Specimen files (include/ddem/specimen/specimen_io.hpp): CSV and HDF5 round trips bit for bit, the
// HDF5 layouts accepted, and the messages for bad files.
#include <gtest/gtest.h>
#include <hdf5.h>

#include <cstring>
#include <fstream>
#include <string>
#include <vector>

#include "ddem/core/random.hpp"
#include "ddem/io/scenario.hpp"
#include "ddem/specimen/specimen.hpp"
#include "ddem/specimen/specimen_io.hpp"
#include "test_paths.hpp"

namespace ddem {
namespace {

// Awkward doubles: wide exponents, negative zero, numbers needing all 17 digits.
SpecimenParticles awkward_specimen() {
  SplitMix64 rng(42);
  SpecimenParticles s;
  for (int i = 0; i < 200; ++i) {
    s.x.push_back({rng.symmetric() * 1e-3, rng.symmetric() * 1e7, rng.symmetric() * 1e-300});
    s.radius.push_back(rng.uniform() * 1e-3 + 1e-9);
  }
  s.x[0] = {-0.0, 0.1, 1.0 / 3.0};
  s.radius[0] = 5e-324;  // the smallest positive double
  return s;
}

bool bitwise_equal(const SpecimenParticles& a, const SpecimenParticles& b) {
  return a.size() == b.size() &&
         std::memcmp(a.x.data(), b.x.data(), a.size() * sizeof(Vec3)) == 0 &&
         std::memcmp(a.radius.data(), b.radius.data(), a.size() * sizeof(double)) == 0;
}

std::string error_of(const std::string& path) {
  try {
    read_specimen_file(path);
  } catch (const InputError& e) {
    return e.what();
  }
  return "(no error)";
}

void expect_contains(const std::string& msg, std::initializer_list<std::string> parts) {
  for (const auto& p : parts)
    EXPECT_NE(msg.find(p), std::string::npos) << msg << "\n  lacks: " << p;
}

// Writes an HDF5 file with the given datasets (raw HDF5 calls, independent of the writer).
struct RawDataset {
  std::string name;
  std::vector<hsize_t> dims;
  hid_t type;  // memory and file type
  const void* data;
};

void write_raw(const std::string& path, const std::vector<RawDataset>& sets) {
  const hid_t f = H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
  ASSERT_GE(f, 0);
  for (const auto& d : sets) {
    const hid_t space = H5Screate_simple(static_cast<int>(d.dims.size()), d.dims.data(), nullptr);
    const hid_t set =
        H5Dcreate2(f, d.name.c_str(), d.type, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    H5Dwrite(set, d.type, H5S_ALL, H5S_ALL, H5P_DEFAULT, d.data);
    H5Dclose(set);
    H5Sclose(space);
  }
  H5Fclose(f);
}

TEST(SpecimenCsv, RoundTripBitwise) {
  const std::string path = test::scratch_dir("specimen_io_csv") + "/s.csv";
  const SpecimenParticles s = awkward_specimen();
  write_particle_csv(path, s);
  EXPECT_TRUE(bitwise_equal(read_particle_csv(path), s));
  EXPECT_TRUE(bitwise_equal(read_specimen_file(path), s));
  std::ifstream in(path);
  std::string header;
  std::getline(in, header);
  EXPECT_EQ(header, "x,y,z,radius");
}

TEST(SpecimenCsv, UnwritablePathAndBadRows) {
  const std::string dir = test::scratch_dir("specimen_io_csv_bad");
  try {
    write_particle_csv(dir + "/no/such/dir/s.csv", awkward_specimen());
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    expect_contains(e.what(), {"cannot write particle file", "no/such/dir/s.csv"});
  }
  const std::string path = dir + "/bad.csv";
  std::ofstream(path) << "x,y,z,radius\n1,2,3,0.5\n1,2,3,-0.5\n";
  expect_contains(error_of(path), {path + ":3: ", "radius", "expected a number > 0"});
}

TEST(SpecimenHdf5, RoundTripBitwiseWithBonds) {
  const std::string dir = test::scratch_dir("specimen_io_h5");
  const std::string path = dir + "/s.h5";
  const SpecimenParticles s = awkward_specimen();
  const std::vector<std::array<std::int64_t, 2>> bonds = {{0, 1}, {5, 199}, {198, 3}};
  write_specimen_hdf5(path, s, bonds);
  const SpecimenFile f = read_specimen_hdf5(path);
  EXPECT_TRUE(bitwise_equal(f.particles, s));
  EXPECT_EQ(f.bonds, bonds);
  // Without bonds, through the dispatching writer and reader (.H5 in capitals is HDF5 too).
  const std::string upper = dir + "/t.H5";
  write_specimen_file(upper, s);
  EXPECT_TRUE(bitwise_equal(read_specimen_file(upper), s));
  EXPECT_TRUE(read_specimen_hdf5(upper).bonds.empty());
  // build_specimen dispatches by extension.
  SpecimenSpec spec;
  spec.file = path;
  EXPECT_TRUE(bitwise_equal(build_specimen(spec), s));
}

TEST(SpecimenHdf5, SeparateCoordinateDatasetsAndFloat32) {
  const std::string path = test::scratch_dir("specimen_io_xyz") + "/xyz.h5";
  const double x[2] = {1, 2}, y[2] = {3, 4}, z[2] = {5, 6};
  const float radius[2] = {0.5f, 0.25f};
  write_raw(path, {{"x", {2}, H5T_NATIVE_DOUBLE, x},
                   {"y", {2}, H5T_NATIVE_DOUBLE, y},
                   {"z", {2}, H5T_NATIVE_DOUBLE, z},
                   {"radius", {2}, H5T_NATIVE_FLOAT, radius}});
  const SpecimenParticles s = read_specimen_file(path);
  ASSERT_EQ(s.size(), 2u);
  EXPECT_EQ(s.x[1], (Vec3{2, 4, 6}));
  EXPECT_EQ(s.radius[1], 0.25);
}

TEST(SpecimenHdf5, BadFilesNameFileAndDataset) {
  const std::string dir = test::scratch_dir("specimen_io_bad");
  const double pos[6] = {0, 0, 0, 1, 0, 0};
  const double r2[2] = {0.5, 0.5};
  const std::string p = dir + "/";

  expect_contains(error_of(p + "missing.h5"), {"cannot open particle file", "missing.h5"});

  std::ofstream(p + "text.h5") << "x,y,z,radius\n0,0,0,1\n";
  expect_contains(error_of(p + "text.h5"), {p + "text.h5", "expected an HDF5 file", "not HDF5"});

  write_raw(p + "noradius.h5", {{"position", {2, 3}, H5T_NATIVE_DOUBLE, pos}});
  expect_contains(error_of(p + "noradius.h5"),
                  {p + "noradius.h5", "dataset 'radius'", "missing", "N = 2"});

  write_raw(p + "noposition.h5", {{"radius", {2}, H5T_NATIVE_DOUBLE, r2}});
  expect_contains(error_of(p + "noposition.h5"),
                  {p + "noposition.h5", "dataset 'position'", "missing", "'x', 'y', 'z'"});

  write_raw(p + "shape.h5",
            {{"position", {3, 2}, H5T_NATIVE_DOUBLE, pos}, {"radius", {2}, H5T_NATIVE_DOUBLE, r2}});
  expect_contains(error_of(p + "shape.h5"),
                  {"dataset 'position'", "expected shape N x 3", "got 3 x 2"});

  const double r3[3] = {0.5, 0.5, 0.5};
  write_raw(p + "count.h5",
            {{"position", {2, 3}, H5T_NATIVE_DOUBLE, pos}, {"radius", {3}, H5T_NATIVE_DOUBLE, r3}});
  expect_contains(error_of(p + "count.h5"), {"dataset 'radius'", "expected shape 2", "got 3"});

  const long long ipos[6] = {0, 0, 0, 1, 0, 0};
  write_raw(p + "type.h5",
            {{"position", {2, 3}, H5T_NATIVE_LLONG, ipos}, {"radius", {2}, H5T_NATIVE_DOUBLE, r2}});
  expect_contains(error_of(p + "type.h5"),
                  {"dataset 'position'", "expected floating-point numbers", "got integers"});

  const double rneg[2] = {0.5, 0.0};
  write_raw(p + "zero.h5", {{"position", {2, 3}, H5T_NATIVE_DOUBLE, pos},
                            {"radius", {2}, H5T_NATIVE_DOUBLE, rneg}});
  expect_contains(error_of(p + "zero.h5"), {"dataset 'radius'", "> 0", "got 0 in row 1"});

  const std::int64_t bad_bonds[2] = {0, 2};
  write_raw(p + "bonds.h5", {{"position", {2, 3}, H5T_NATIVE_DOUBLE, pos},
                             {"radius", {2}, H5T_NATIVE_DOUBLE, r2},
                             {"bonds", {1, 2}, H5T_NATIVE_INT64, bad_bonds}});
  expect_contains(error_of(p + "bonds.h5"), {"dataset 'bonds'", "[0, 2)", "got [0, 2] in row 0"});

  write_raw(p + "xy.h5", {{"x", {2}, H5T_NATIVE_DOUBLE, r2},
                          {"y", {2}, H5T_NATIVE_DOUBLE, r2},
                          {"radius", {2}, H5T_NATIVE_DOUBLE, r2}});
  expect_contains(error_of(p + "xy.h5"), {"dataset 'z'", "missing"});

  // A good file still reads after the failures (HDF5's error state is clean).
  write_raw(p + "good.h5",
            {{"position", {2, 3}, H5T_NATIVE_DOUBLE, pos}, {"radius", {2}, H5T_NATIVE_DOUBLE, r2}});
  EXPECT_EQ(read_specimen_file(p + "good.h5").size(), 2u);
}

}  // namespace
}  // namespace ddem
