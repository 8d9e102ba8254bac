// SnapshotWriter and TimeSeriesWriter under MPI: each rank owns a rank-dependent number of
// particles (rank 1 none) plus ghosts that must not be written; rank 0 reads the files back.
#include <gtest/gtest.h>
#include <hdf5.h>
#include <mpi.h>

#include <algorithm>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <functional>
#include <regex>
#include <set>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "ddem/io/output.hpp"
#include "mpi_support.hpp"
#include "test_paths.hpp"

namespace fs = std::filesystem;
using ddem::ParticleStore;
using ddem::Sym3;
using ddem::Vec3;

namespace {

using ddem::test::rank_of;  // of MPI_COMM_WORLD
using ddem::test::size_of;

// Rank 1 owns none (when there is more than one rank), the others 3 + 2 r.
std::size_t owned_count(int rank, int size) { return size > 1 && rank == 1 ? 0 : 3 + 2 * rank; }
std::int64_t make_gid(int rank, std::size_t k) { return 1000 * rank + 7 * k + 5; }

// Deterministic fields of particle `id` in snapshot `snap`, so rank 0 can predict them all.
Vec3 initial_position(std::int64_t id) { return {0.001 * id, -0.5 * id, 2.0 + id}; }
Vec3 displacement_of(std::int64_t id, int snap) {
  return {1e-3 * (snap + 1), -2e-4 * id * (snap + 1), 3e-5 * snap};
}
Sym3 stress_of(std::int64_t id, int snap) {
  const double b = 1e6 * id + 1e3 * snap;
  return {b + 1, b + 2, b + 3, b + 4, b + 5, b + 6};
}
Sym3 strain_of(std::int64_t id, int snap) {
  const double b = 1e-3 * id + 1e-6 * snap;
  return {b + 0.1, b + 0.2, b + 0.3, b + 0.4, b + 0.5, b + 0.6};
}
double radius_of(std::int64_t id) { return 1e-3 * (1 + id % 5); }
std::int32_t contacts_of(std::int64_t id, int snap) { return static_cast<int>(id % 7) + snap; }

// This rank's particles in snapshot `snap`, followed by ghosts carrying other ranks' ids and
// absurd values: writing any of them would show up as a duplicate id or a wrong value.
ParticleStore make_store(int snap) {
  const int rank = rank_of(), size = size_of();
  ParticleStore p;
  const std::size_t n = owned_count(rank, size);
  for (std::size_t k = 0; k < n; ++k) {
    const std::int64_t id = make_gid(rank, k);
    const std::size_t i = p.push_back(id, initial_position(id), radius_of(id), 2600.0);
    p.x[i] = initial_position(id) + displacement_of(id, snap);
    p.v[i] = {1.0 * id, 2.0, -3.0 * snap};
    p.w[i] = {0.5, -0.25 * id, 10.0};
    p.stress[i] = stress_of(id, snap);
    p.strain[i] = strain_of(id, snap);
    p.n_contacts[i] = contacts_of(id, snap);
    p.n_broken[i] = static_cast<std::int32_t>(id % 3);
  }
  p.n_owned = n;
  const int neighbor = (rank + 1) % size;
  for (std::size_t k = 0; k < 2; ++k) {
    const std::int64_t id = owned_count(neighbor, size) > k ? make_gid(neighbor, k) : -1 - k;
    const std::size_t i = p.push_back(id, {1e9, 1e9, 1e9}, 1e9, 1.0);
    p.stress[i] = {1e30, 1e30, 1e30, 1e30, 1e30, 1e30};
    p.n_contacts[i] = -99;
  }
  return p;
}

// ---- minimal HDF5 reading (rank 0, default serial driver), every id closed by RAII ----

struct Id {
  hid_t id;
  herr_t (*closer)(hid_t);
  ~Id() {
    if (id >= 0) closer(id);
  }
};

std::vector<hsize_t> dataset_dims(hid_t file, const char* name) {
  Id dset{H5Dopen2(file, name, H5P_DEFAULT), H5Dclose};
  if (dset.id < 0) throw std::runtime_error(std::string("cannot open dataset ") + name);
  Id space{H5Dget_space(dset.id), H5Sclose};
  std::vector<hsize_t> dims(H5Sget_simple_extent_ndims(space.id));
  H5Sget_simple_extent_dims(space.id, dims.data(), nullptr);
  return dims;
}

template <class T>
std::vector<T> read_dataset(hid_t file, const char* name, hid_t mem_type) {
  std::size_t count = 1;
  for (hsize_t d : dataset_dims(file, name)) count *= d;
  std::vector<T> data(std::max<std::size_t>(count, 1));
  Id dset{H5Dopen2(file, name, H5P_DEFAULT), H5Dclose};
  if (H5Dread(dset.id, mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data.data()) < 0) {
    throw std::runtime_error(std::string("cannot read dataset ") + name);
  }
  data.resize(count);
  return data;
}

template <class T>
T read_attribute(hid_t file, const char* name, hid_t mem_type) {
  Id attr{H5Aopen(file, name, H5P_DEFAULT), H5Aclose};
  if (attr.id < 0) throw std::runtime_error(std::string("cannot open attribute ") + name);
  T value{};
  if (H5Aread(attr.id, mem_type, &value) < 0) {
    throw std::runtime_error(std::string("cannot read attribute ") + name);
  }
  return value;
}

// Open HDF5 files, datasets, groups, named datatypes and attributes in this process (HDF5 has
// no public count of dataspaces or property lists): a writer leaking one changes the count.
ssize_t open_hdf5_objects() { return H5Fget_obj_count(H5F_OBJ_ALL, H5F_OBJ_ALL); }

std::string read_text(const fs::path& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

int count_of(const std::string& text, const std::string& what) {
  int n = 0;
  for (auto pos = text.find(what); pos != std::string::npos; pos = text.find(what, pos + 1)) ++n;
  return n;
}

std::vector<fs::path> tmp_files(const fs::path& dir) {
  std::vector<fs::path> found;
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    if (e.path().extension() == ".tmp") found.push_back(e.path());
  }
  return found;
}

// Runs `check` on rank 0 only and then lines the ranks up again; a fatal assertion inside
// `check` returns from it alone, so no rank is left waiting.
void on_rank0(const std::function<void()>& check) {
  if (rank_of() == 0) check();
  MPI_Barrier(MPI_COMM_WORLD);
}

// Rank 0 reads snapshot `file` back and compares it with what every rank wrote.
void check_snapshot(const fs::path& file, int snap, double time, std::int64_t step) {
  const int size = size_of();
  std::vector<std::int64_t> expected_ids;  // rank order, as the slabs are laid out
  for (int r = 0; r < size; ++r) {
    for (std::size_t k = 0; k < owned_count(r, size); ++k) expected_ids.push_back(make_gid(r, k));
  }
  const std::size_t n = expected_ids.size();

  ASSERT_TRUE(fs::exists(file)) << file;
  Id h5{H5Fopen(file.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), H5Fclose};
  ASSERT_GE(h5.id, 0) << file;

  EXPECT_EQ(read_attribute<double>(h5.id, "time", H5T_NATIVE_DOUBLE), time);
  EXPECT_EQ(read_attribute<std::int64_t>(h5.id, "step", H5T_NATIVE_INT64), step);
  EXPECT_EQ(read_attribute<std::int64_t>(h5.id, "n_particles", H5T_NATIVE_INT64),
            static_cast<std::int64_t>(n));

  EXPECT_EQ(dataset_dims(h5.id, "id"), (std::vector<hsize_t>{n}));
  EXPECT_EQ(dataset_dims(h5.id, "position"), (std::vector<hsize_t>{n, 3}));
  EXPECT_EQ(dataset_dims(h5.id, "stress"), (std::vector<hsize_t>{n, 6}));
  EXPECT_EQ(dataset_dims(h5.id, "contacts"), (std::vector<hsize_t>{n}));

  const auto ids = read_dataset<std::int64_t>(h5.id, "id", H5T_NATIVE_INT64);
  ASSERT_EQ(ids.size(), n);
  EXPECT_EQ(ids, expected_ids);  // each rank's slab in rank order
  EXPECT_EQ(std::set<std::int64_t>(ids.begin(), ids.end()).size(), n) << "duplicate ids";

  const auto pos = read_dataset<double>(h5.id, "position", H5T_NATIVE_DOUBLE);
  const auto disp = read_dataset<double>(h5.id, "displacement", H5T_NATIVE_DOUBLE);
  const auto vel = read_dataset<double>(h5.id, "velocity", H5T_NATIVE_DOUBLE);
  const auto rad = read_dataset<double>(h5.id, "radius", H5T_NATIVE_DOUBLE);
  const auto stress = read_dataset<double>(h5.id, "stress", H5T_NATIVE_DOUBLE);
  const auto strain = read_dataset<double>(h5.id, "strain", H5T_NATIVE_DOUBLE);
  std::vector<std::vector<double>> stress_c, strain_c;  // xdmf/<tensor>_<c>, Voigt order
  for (const char* c : {"xx", "yy", "zz", "xy", "yz", "xz"}) {
    stress_c.push_back(
        read_dataset<double>(h5.id, ("xdmf/stress_" + std::string(c)).c_str(), H5T_NATIVE_DOUBLE));
    strain_c.push_back(
        read_dataset<double>(h5.id, ("xdmf/strain_" + std::string(c)).c_str(), H5T_NATIVE_DOUBLE));
  }
  const auto contacts = read_dataset<std::int32_t>(h5.id, "contacts", H5T_NATIVE_INT32);
  const auto broken = read_dataset<std::int32_t>(h5.id, "broken_bonds", H5T_NATIVE_INT32);
  const auto conn = read_dataset<std::int64_t>(h5.id, "connectivity", H5T_NATIVE_INT64);
  ASSERT_EQ(pos.size(), 3 * n);
  ASSERT_EQ(disp.size(), 3 * n);
  ASSERT_EQ(vel.size(), 3 * n);
  ASSERT_EQ(rad.size(), n);
  ASSERT_EQ(stress.size(), 6 * n);
  ASSERT_EQ(strain.size(), 6 * n);
  for (int c = 0; c < 6; ++c) {
    ASSERT_EQ(stress_c[c].size(), n);
    ASSERT_EQ(strain_c[c].size(), n);
  }
  ASSERT_EQ(contacts.size(), n);
  ASSERT_EQ(broken.size(), n);
  ASSERT_EQ(conn.size(), n);

  for (std::size_t i = 0; i < n; ++i) {
    const std::int64_t id = ids[i];
    const Vec3 x = initial_position(id) + displacement_of(id, snap);
    const Vec3 d = x - initial_position(id);  // what the writer computes, bit for bit
    for (int k = 0; k < 3; ++k) {
      EXPECT_EQ(pos[3 * i + k], x[k]) << "id " << id;
      EXPECT_EQ(disp[3 * i + k], d[k]) << "id " << id;
    }
    EXPECT_EQ(vel[3 * i], 1.0 * id);
    EXPECT_EQ(vel[3 * i + 2], -3.0 * snap);
    EXPECT_EQ(rad[i], radius_of(id));
    const Sym3 s = stress_of(id, snap), e = strain_of(id, snap);
    const double voigt[6] = {s.xx, s.yy, s.zz, s.xy, s.yz, s.xz};
    const double strain_voigt[6] = {e.xx, e.yy, e.zz, e.xy, e.yz, e.xz};
    for (int k = 0; k < 6; ++k) {
      EXPECT_EQ(stress[6 * i + k], voigt[k]) << "id " << id << " component " << k;
      EXPECT_EQ(stress_c[k][i], voigt[k]) << "id " << id << " component " << k;
      EXPECT_EQ(strain_c[k][i], strain_voigt[k]) << "id " << id << " component " << k;
      EXPECT_EQ(strain[6 * i + k], strain_voigt[k]) << "id " << id << " component " << k;
    }
    EXPECT_EQ(contacts[i], contacts_of(id, snap));
    EXPECT_EQ(broken[i], id % 3);
    EXPECT_EQ(conn[i], static_cast<std::int64_t>(i));
  }
}

TEST(SnapshotWriter, WritesOwnedParticlesOfEveryRankAndAnXdmfIndex) {
  const fs::path dir = ddem::test::scratch_dir("output_snapshots");
  ddem::SnapshotWriter writer(MPI_COMM_WORLD, dir.string());
  on_rank0([&] { EXPECT_TRUE(fs::is_directory(dir / "snapshots")); });

  const auto ids_before = open_hdf5_objects();
  EXPECT_EQ(ids_before, 0);
  writer.write(make_store(0), 0.0, 0);
  writer.write(make_store(1), 1.25e-3, 150);
  EXPECT_EQ(writer.count(), 2);
  EXPECT_EQ(open_hdf5_objects(), ids_before) << "HDF5 identifiers left open";

  on_rank0([&] { check_snapshot(dir / "snapshots/snap_000000000.h5", 0, 0.0, 0); });
  on_rank0([&] { check_snapshot(dir / "snapshots/snap_000000150.h5", 1, 1.25e-3, 150); });
  on_rank0([&] {
    EXPECT_TRUE(tmp_files(dir).empty()) << tmp_files(dir).front();

    const std::string xdmf = read_text(dir / "particles.xdmf");
    ASSERT_FALSE(xdmf.empty());
    EXPECT_NE(xdmf.find("CollectionType=\"Temporal\""), std::string::npos);
    EXPECT_EQ(count_of(xdmf, "GridType=\"Uniform\""), 2);
    EXPECT_EQ(count_of(xdmf, "<Time Value="), 2);
    EXPECT_EQ(count_of(xdmf, "TopologyType=\"Polyvertex\""), 2);
    // Stress and strain one scalar per component, as every ParaView reader names them right.
    EXPECT_EQ(count_of(xdmf, "AttributeType=\"Tensor"), 0);
    for (const char* c : {"xx", "yy", "zz", "xy", "yz", "xz"}) {
      for (const char* t : {"stress_", "strain_"}) {
        const std::string label = std::string(t) + c;
        EXPECT_EQ(count_of(xdmf, "<Attribute Name=\"" + label + "\" AttributeType=\"Scalar\""), 2);
        EXPECT_EQ(count_of(xdmf, ":/xdmf/" + label + "<"), 2);
      }
    }
    EXPECT_NE(xdmf.find("<Attribute Name=\"radius\" AttributeType=\"Scalar\""), std::string::npos);
    std::size_t n = 0;
    for (int r = 0; r < size_of(); ++r) n += owned_count(r, size_of());
    EXPECT_NE(xdmf.find("NumberOfElements=\"" + std::to_string(n) + "\""), std::string::npos);

    // Every heavy-data reference is relative and names an existing dataset.
    const std::regex ref(R"(>([^<>:]+\.h5):/([\w/]+)<)");
    std::set<std::string> files;
    int refs = 0;
    for (std::sregex_iterator it(xdmf.begin(), xdmf.end(), ref), end; it != end; ++it, ++refs) {
      const fs::path file = (*it)[1].str();
      EXPECT_TRUE(file.is_relative()) << file;
      ASSERT_TRUE(fs::exists(dir / file)) << file;
      files.insert(file.string());
      Id h5{H5Fopen((dir / file).c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), H5Fclose};
      EXPECT_GT(H5Lexists(h5.id, (*it)[2].str().c_str(), H5P_DEFAULT), 0) << (*it)[0];
    }
    EXPECT_EQ(refs, 2 * 21);  // connectivity, position and 7 + 12 attributes per grid
    EXPECT_EQ(files, (std::set<std::string>{"snapshots/snap_000000000.h5",
                                            "snapshots/snap_000000150.h5"}));
  });
}

TEST(SnapshotWriter, RewritingAStepReplacesItsEntry) {
  const fs::path dir = ddem::test::scratch_dir("output_rewrite");
  ddem::SnapshotWriter writer(MPI_COMM_WORLD, dir.string());
  writer.write(make_store(0), 0.0, 7);
  writer.write(make_store(1), 0.5, 7);
  EXPECT_EQ(writer.count(), 1);
  on_rank0([&] {
    check_snapshot(dir / "snapshots/snap_000000007.h5", 1, 0.5, 7);
    EXPECT_EQ(count_of(read_text(dir / "particles.xdmf"), "GridType=\"Uniform\""), 1);
    EXPECT_TRUE(tmp_files(dir).empty());
  });
}

TEST(SnapshotWriter, NoParticlesAnywhere) {
  const fs::path dir = ddem::test::scratch_dir("output_empty");
  ddem::SnapshotWriter writer(MPI_COMM_WORLD, dir.string());
  ParticleStore empty;
  empty.push_back(3, {1, 2, 3}, 1.0, 1.0);  // a ghost only
  writer.write(empty, 2.0, 1);
  on_rank0([&] {
    const fs::path file = dir / "snapshots/snap_000000001.h5";
    Id h5{H5Fopen(file.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), H5Fclose};
    ASSERT_GE(h5.id, 0);
    EXPECT_EQ(dataset_dims(h5.id, "id"), (std::vector<hsize_t>{0}));
    EXPECT_EQ(dataset_dims(h5.id, "stress"), (std::vector<hsize_t>{0, 6}));
    EXPECT_EQ(read_attribute<std::int64_t>(h5.id, "n_particles", H5T_NATIVE_INT64), 0);
  });
}

TEST(SnapshotWriter, InconsistentStoreThrowsOnEveryRank) {
  const fs::path dir = ddem::test::scratch_dir("output_inconsistent");
  ddem::SnapshotWriter writer(MPI_COMM_WORLD, dir.string());
  ParticleStore p = make_store(0);
  if (rank_of() == size_of() - 1) p.n_owned = p.size() + 1;  // only one rank is wrong
  EXPECT_THROW(writer.write(p, 0.0, 0), std::invalid_argument);
  EXPECT_EQ(writer.count(), 0);
}

TEST(SnapshotWriter, UncreatableDirectoryThrowsOnEveryRank) {
  const fs::path dir = ddem::test::scratch_dir("output_blocked");
  on_rank0([&] { std::ofstream(dir / "file") << "not a directory\n"; });
  EXPECT_THROW(ddem::SnapshotWriter(MPI_COMM_WORLD, (dir / "file").string()), std::runtime_error);
}

TEST(SnapshotWriter, HdfFailureThrowsNamingTheFile) {
  const fs::path dir = ddem::test::scratch_dir("output_hdf_failure");
  ddem::SnapshotWriter writer(MPI_COMM_WORLD, dir.string());
  // The snapshot directory disappears behind the writer's back: H5Fcreate must fail.
  on_rank0([&] { fs::remove_all(dir / "snapshots"); });
  const auto ids_before = open_hdf5_objects();
  try {
    writer.write(make_store(0), 0.0, 42);
    ADD_FAILURE() << "no exception";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("snap_000000042.h5"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("create the file"), std::string::npos) << e.what();
  }
  EXPECT_EQ(open_hdf5_objects(), ids_before) << "HDF5 identifiers left open after a failure";
  EXPECT_EQ(writer.count(), 0);
  on_rank0([&] { EXPECT_FALSE(fs::exists(dir / "particles.xdmf")); });
}

// ---- TimeSeriesWriter ----

std::vector<std::string> lines_of(const fs::path& path) {
  std::ifstream in(path);
  std::vector<std::string> lines;
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

TEST(TimeSeriesWriter, HeaderAndFlushedRows) {
  const fs::path path = fs::path(ddem::test::scratch_dir("output_series")) / "series.csv";
  {
    ddem::TimeSeriesWriter series(MPI_COMM_WORLD, path.string(),
                                  {"time", "applied_load", "shortening"});
    series.row({0.0, 1.5, -2.25e-5});
    series.row({1.0 / 3.0, 12345678901.0, 1e-300});
    // Rows reach the file before the writer goes away.
    on_rank0([&] {
      const auto lines = lines_of(path);
      ASSERT_EQ(lines.size(), 3u);
      EXPECT_EQ(lines[0], "time,applied_load,shortening");
      EXPECT_EQ(lines[1], "0,1.5,-2.25e-05");
      EXPECT_EQ(lines[2], "0.3333333333,1.23456789e+10,1e-300");
    });
    EXPECT_THROW(series.row({1.0, 2.0}), std::invalid_argument);
    EXPECT_THROW(series.row({1.0, 2.0, 3.0, 4.0}), std::invalid_argument);
    series.row({2.0, 3.0, 4.0});
  }
  on_rank0([&] {
    const auto lines = lines_of(path);
    ASSERT_EQ(lines.size(), 4u);
    EXPECT_EQ(lines[3], "2,3,4");
  });
}

TEST(TimeSeriesWriter, UnwritablePathThrowsOnEveryRankNamingIt) {
  const fs::path path =
      fs::path(ddem::test::scratch_dir("output_series_bad")) / "missing" / "series.csv";
  try {
    ddem::TimeSeriesWriter series(MPI_COMM_WORLD, path.string(), {"time", "x"});
    ADD_FAILURE() << "no exception";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(path.string()), std::string::npos) << e.what();
  }
}

TEST(TimeSeriesWriter, BadColumnNamesAreRejected) {
  const fs::path dir = ddem::test::scratch_dir("output_series_columns");
  EXPECT_THROW(ddem::TimeSeriesWriter(MPI_COMM_WORLD, (dir / "a.csv").string(), {}),
               std::invalid_argument);
  EXPECT_THROW(ddem::TimeSeriesWriter(MPI_COMM_WORLD, (dir / "b.csv").string(), {"t", "a,b"}),
               std::invalid_argument);
}

}  // namespace
