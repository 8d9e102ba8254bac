// Particle files read by slices (build_specimen_slice): HDF5 by hyperslab on every rank, CSV
// by rank 0 in chunks scattered to the ranks of the ids' blocks. Each rank's block is bit for
// bit the serial reader's rows of those ids, on any rank count; bad files give exactly the
// serial reader's message (file and line or row), whichever rank's slice holds the bad row;
// and a run from an HDF5 or a CSV file (ids shuffled) ends in the same bits on 1 rank and on
// all of them.
#include <gtest/gtest.h>
#include <mpi.h>

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <numeric>
#include <sstream>
#include <string>
#include <vector>

#include "ddem/io/scenario.hpp"
#include "ddem/solver/simulation.hpp"
#include "ddem/specimen/specimen.hpp"
#include "test_paths.hpp"

namespace {

using ddem::SpecimenParticles;

int world_rank() {
  int r = 0;
  MPI_Comm_rank(MPI_COMM_WORLD, &r);
  return r;
}
int world_size() {
  int s = 1;
  MPI_Comm_size(MPI_COMM_WORLD, &s);
  return s;
}

// A randomised lattice (radii and positions with all their bits in use).
SpecimenParticles lattice() {
  ddem::LatticeSpec spec;
  spec.type = ddem::LatticeType::simple_cubic;
  spec.counts = {5, 4, 7};
  spec.radius = 1.0e-3;
  spec.jitter = 0.02;
  spec.radius_variation = 0.05;
  spec.seed = 7;
  return ddem::generate_lattice(spec);
}

// CSV rows x,y,z,radius,id in a shuffled order (row k holds id perm[k]).
std::string shuffled_csv(const SpecimenParticles& s, std::vector<std::size_t>& perm) {
  perm.resize(s.size());
  std::iota(perm.begin(), perm.end(), std::size_t{0});
  for (std::size_t k = 0; k < perm.size(); ++k)
    std::swap(perm[k], perm[(k * 37 + 11) % perm.size()]);
  std::ostringstream out;
  out << "x,y,z,radius,id\n";
  char line[160];
  for (std::size_t i : perm) {
    std::snprintf(line, sizeof line, "%.17g,%.17g,%.17g,%.17g,%zu\n", s.x[i].x, s.x[i].y, s.x[i].z,
                  s.radius[i], i);
    out << line;
  }
  return out.str();
}

// Rank 0 writes `text` to `path`; every rank waits.
void write_text(const std::string& path, const std::string& text) {
  if (world_rank() == 0) std::ofstream(path, std::ios::binary) << text;
  MPI_Barrier(MPI_COMM_WORLD);
}

ddem::SpecimenSpec file_spec(const std::string& path) {
  ddem::SpecimenSpec spec;
  spec.file = path;
  return spec;
}

// The message of a serial call and of build_specimen_slice on all ranks ("(none)" if none).
template <class F>
std::string message_of(F&& f) {
  try {
    f();
  } catch (const ddem::InputError& e) {
    return e.what();
  }
  return "(none)";
}

// This rank's block equals the serial reader's rows of its ids, bit for bit.
void expect_block_of(const ddem::SpecimenSlice& slice, const SpecimenParticles& whole) {
  const std::int64_t n = static_cast<std::int64_t>(whole.size());
  const int r = world_rank(), p = world_size();
  ASSERT_EQ(slice.n_global, n);
  ASSERT_EQ(slice.size(), static_cast<std::size_t>(n * (r + 1) / p - n * r / p));
  for (std::size_t k = 0; k < slice.size(); ++k) {
    const std::int64_t id = n * r / p + static_cast<std::int64_t>(k);
    EXPECT_EQ(slice.id[k], id);
    EXPECT_EQ(std::memcmp(&slice.x[k], &whole.x[id], sizeof(ddem::Vec3)), 0) << "id " << id;
    EXPECT_EQ(std::memcmp(&slice.radius[k], &whole.radius[id], sizeof(double)), 0) << "id " << id;
  }
}

class ParticleFiles : public ::testing::Test {
 protected:
  void SetUp() override {
    scratch_ = ddem::test::scratch_dir("particle_files");
    MPI_Barrier(MPI_COMM_WORLD);  // every rank has made (emptied) the directory
    s_ = lattice();
    if (world_rank() == 0) {
      ddem::write_specimen_hdf5(scratch_ + "/p.h5", s_);
      ddem::write_particle_csv(scratch_ + "/p.csv", s_);
    }
    write_text(scratch_ + "/shuffled.csv", shuffled_csv(s_, perm_));
  }
  // No rank empties the directory for the next test while another still reads from it.
  void TearDown() override { MPI_Barrier(MPI_COMM_WORLD); }
  std::string scratch_;
  SpecimenParticles s_;
  std::vector<std::size_t> perm_;
};

TEST_F(ParticleFiles, EachRankGetsItsBlockBitForBit) {
  for (const char* name : {"p.h5", "p.csv", "shuffled.csv"}) {
    SCOPED_TRACE(name);
    const std::string path = scratch_ + "/" + name;
    const ddem::SpecimenSlice slice = ddem::build_specimen_slice(MPI_COMM_WORLD, file_spec(path));
    expect_block_of(slice, ddem::read_specimen_file(path));
    expect_block_of(slice, s_);  // %.17g and HDF5 both keep every bit
  }
}

TEST_F(ParticleFiles, BadRowsGiveTheSerialReadersMessageWhicheverRankFindsThem) {
  const std::vector<std::string> rows = [&] {
    std::vector<std::string> out;
    std::istringstream in(shuffled_csv(s_, perm_));
    for (std::string line; std::getline(in, line);) out.push_back(line);
    return out;
  }();
  const std::size_t n = rows.size() - 1, last = rows.size() - 1;  // the header is line 1
  auto join = [](const std::vector<std::string>& lines) {
    std::string t;
    for (const auto& l : lines) t += l + "\n";
    return t;
  };
  // A repeated id late in the file (another rank's block), an id out of range, and both
  // (the earlier line wins, as in the serial reader).
  std::vector<std::string> repeated = rows, out_of_range = rows, both = rows;
  const std::string id_of_row2 = rows[2].substr(rows[2].rfind(',') + 1);
  repeated[last] = rows[last].substr(0, rows[last].rfind(',') + 1) + id_of_row2;
  out_of_range[last - 3] =
      rows[last - 3].substr(0, rows[last - 3].rfind(',') + 1) + std::to_string(n + 5);
  both[last] = repeated[last];
  both[last - 3] = out_of_range[last - 3];
  std::vector<std::string> bad_radius = rows;
  bad_radius[last - 1] = "0,0,0,-1," + rows[last - 1].substr(rows[last - 1].rfind(',') + 1);
  const std::pair<const char*, std::vector<std::string>> cases[] = {{"repeated.csv", repeated},
                                                                    {"range.csv", out_of_range},
                                                                    {"both.csv", both},
                                                                    {"radius.csv", bad_radius}};
  for (const auto& [name, lines] : cases) {
    SCOPED_TRACE(name);
    const std::string path = scratch_ + "/" + name;
    write_text(path, join(lines));
    const std::string serial = message_of([&] { ddem::read_particle_csv(path); });
    const std::string sliced =
        message_of([&] { ddem::build_specimen_slice(MPI_COMM_WORLD, file_spec(path)); });
    EXPECT_NE(serial, "(none)");
    EXPECT_EQ(sliced, serial);
  }
  // HDF5: a bad radius in the last row (the last rank's slice) and a bond naming no particle.
  SpecimenParticles bad = s_;
  bad.radius.back() = 0;
  const std::string bad_h5 = scratch_ + "/bad_radius.h5", bad_bonds = scratch_ + "/bad_bonds.h5";
  if (world_rank() == 0) {
    ddem::write_specimen_hdf5(bad_h5, bad);
    ddem::write_specimen_hdf5(bad_bonds, s_, {{0, 1}, {2, 3}, {4, static_cast<std::int64_t>(n)}});
  }
  MPI_Barrier(MPI_COMM_WORLD);
  for (const std::string& path : {bad_h5, bad_bonds}) {
    const std::string serial = message_of([&] { ddem::read_specimen_hdf5(path); });
    const std::string sliced =
        message_of([&] { ddem::build_specimen_slice(MPI_COMM_WORLD, file_spec(path)); });
    EXPECT_NE(serial, "(none)");
    EXPECT_EQ(sliced, serial);
  }
}

// The first `size` ranks of MPI_COMM_WORLD (MPI_COMM_NULL on the others).
MPI_Comm first_ranks(int size) {
  MPI_Comm c = MPI_COMM_NULL;
  MPI_Comm_split(MPI_COMM_WORLD, world_rank() < size ? 0 : MPI_UNDEFINED, world_rank(), &c);
  return c;
}

// Positions and velocities of every particle, by id, after `steps` steps on comm (on all of
// comm's ranks).
std::vector<double> run_state(MPI_Comm comm, const ddem::Scenario& sc, int steps) {
  ddem::Simulation sim(comm, sc);
  for (int k = 0; k < steps && !sim.unstable(); ++k) sim.step();
  EXPECT_FALSE(sim.unstable()) << sim.instability_message();
  const ddem::ParticleStore& p = sim.particles();
  std::vector<double> mine(6 * static_cast<std::size_t>(sim.global_particle_count()), 0.0);
  for (std::size_t i = 0; i < p.n_owned; ++i)
    for (int k = 0; k < 3; ++k) {
      mine[6 * p.gid[i] + k] = p.x[i][k];
      mine[6 * p.gid[i] + 3 + k] = p.v[i][k];
    }
  std::vector<double> all(mine.size());
  MPI_Allreduce(mine.data(), all.data(), static_cast<int>(mine.size()), MPI_DOUBLE, MPI_SUM,
                comm);  // one non-zero term per entry: exact
  return all;
}

TEST_F(ParticleFiles, RunsFromFilesAreBitwiseTheSameOnAnyRankCount) {
  std::ifstream in(ddem::test::source_path("tests/data/plate_crush.yaml"));
  std::string yaml((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const auto begin = yaml.find("  lattice:"), end = yaml.find("material:");
  ASSERT_NE(begin, std::string::npos);
  ASSERT_NE(end, std::string::npos);
  std::vector<double> reference;
  {
    const ddem::Scenario sc = ddem::parse_scenario_text(yaml, "plate_crush.yaml", {});
    if (MPI_Comm c = first_ranks(1); c != MPI_COMM_NULL) {
      reference = run_state(c, sc, 150);
      MPI_Comm_free(&c);
    }
  }
  for (const char* name : {"p.h5", "shuffled.csv"}) {
    SCOPED_TRACE(name);
    std::string text = yaml;
    text.replace(begin, end - begin, "  file: " + scratch_ + "/" + name + "\n");
    const ddem::Scenario sc = ddem::parse_scenario_text(text, name, {});
    const std::vector<double> all = run_state(MPI_COMM_WORLD, sc, 150);
    if (world_rank() == 0) {
      EXPECT_EQ(all.size(), reference.size());
      EXPECT_TRUE(all.size() == reference.size() &&
                  std::memcmp(all.data(), reference.data(), all.size() * sizeof(double)) == 0)
          << "a run from " << name << " on " << world_size()
          << " ranks differs from the lattice run on 1 rank";
    }
  }
}

}  // namespace
