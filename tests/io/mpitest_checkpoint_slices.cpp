// Checkpoints read by slices (read_checkpoint_slice): each rank reads N / P rows and the state
// is redistributed by id. A restart from a slice-read checkpoint on another rank count (1 -> 3,
// 4 -> 2, and what the launch size allows) ends in exactly the bits of the uninterrupted run;
// no rank holds more than its block; checksums catch a flipped byte in any dataset and name
// it; NaN positions, repeated ids and a stored scenario that does not match the state are
// refused as damaged files, with the same message on every rank.
#include <gtest/gtest.h>
#include <hdf5.h>
#include <mpi.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <string>
#include <vector>

#include "ddem/io/checkpoint.hpp"
#include "ddem/io/scenario.hpp"
#include "ddem/solver/simulation.hpp"
#include "test_paths.hpp"

namespace {

constexpr std::int64_t kSteps = 900;       // total steps of every run
constexpr std::int64_t kCheckpoint = 430;  // the step the interrupted runs stop at

// The complete state in id order, as raw bytes (exact comparison), on rank 0 of comm.
std::vector<unsigned char> state_bytes(const ddem::Simulation& sim, MPI_Comm comm,
                                       const std::string& path) {
  ddem::write_checkpoint(comm, path, sim.checkpoint_state());
  int rank = 0;
  MPI_Comm_rank(comm, &rank);
  std::vector<unsigned char> out;
  if (rank != 0) return out;
  const ddem::CheckpointData d = ddem::read_checkpoint(path);
  auto add = [&](const void* data, std::size_t bytes) {
    const auto* b = static_cast<const unsigned char*>(data);
    out.insert(out.end(), b, b + bytes);
  };
  ddem::for_each_particle_field([&](const auto& row) {
    const auto& field = d.particles.*row.data;
    add(field.data(), field.size() * sizeof(field[0]));
  });
  for (const ddem::ContactRecord& c : d.contacts) {
    add(&c.gid_a, sizeof c.gid_a);
    add(&c.gid_b, sizeof c.gid_b);
    add(&c.state, sizeof c.state);
    add(&c.d0, sizeof c.d0);
    add(&c.f_te, sizeof c.f_te);
  }
  for (const ddem::WallSpringRecord& s : d.wall_springs) {
    add(&s.wall, sizeof s.wall);
    add(&s.gid, sizeof s.gid);
    add(&s.spring, sizeof s.spring);
  }
  add(&d.time, sizeof d.time);
  add(&d.bonds_broken, sizeof d.bonds_broken);
  return out;
}

// The first `size` ranks of MPI_COMM_WORLD (MPI_COMM_NULL on the others).
MPI_Comm first_ranks(int size) {
  int rank = 0;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  MPI_Comm c = MPI_COMM_NULL;
  MPI_Comm_split(MPI_COMM_WORLD, rank < size ? 0 : MPI_UNDEFINED, rank, &c);
  return c;
}

void advance(ddem::Simulation& sim, std::int64_t to_step) {
  while (sim.step_count() < to_step && !sim.unstable()) sim.step();
  ASSERT_FALSE(sim.unstable()) << sim.instability_message();
}

// The InputError message of read_checkpoint_slice on MPI_COMM_WORLD ("(no error)" if none),
// checked to be the same on every rank.
std::string slice_error(const std::string& path) {
  std::string message = "(no error)";
  try {
    ddem::read_checkpoint_slice(MPI_COMM_WORLD, path);
  } catch (const ddem::InputError& e) {
    message = e.what();
  }
  std::vector<char> root(message.begin(), message.end());
  unsigned long n = root.size();
  MPI_Bcast(&n, 1, MPI_UNSIGNED_LONG, 0, MPI_COMM_WORLD);
  root.resize(n);
  MPI_Bcast(root.data(), static_cast<int>(n), MPI_CHAR, 0, MPI_COMM_WORLD);
  EXPECT_EQ(message, std::string(root.begin(), root.end())) << "ranks disagree";
  return message;
}

// Rank 0 copies `from` to `to` with one byte of dataset `name`'s data flipped (offset from
// HDF5: the checkpoint's datasets are contiguous); every rank waits for it.
void flip_byte(const std::string& from, const std::string& to, const char* name, int rank) {
  if (rank == 0)
    [&] {
      std::filesystem::copy_file(from, to, std::filesystem::copy_options::overwrite_existing);
      const hid_t f = H5Fopen(to.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
      const hid_t d = H5Dopen2(f, name, H5P_DEFAULT);
      const haddr_t offset = H5Dget_offset(d);
      H5Dclose(d);
      H5Fclose(f);
      EXPECT_NE(offset, HADDR_UNDEF) << name << " has no data";
      std::fstream io(to, std::ios::in | std::ios::out | std::ios::binary);
      io.seekg(static_cast<std::streamoff>(offset + 5));
      char byte = 0;
      io.read(&byte, 1);
      byte = static_cast<char>(byte ^ 0x10);
      io.seekp(static_cast<std::streamoff>(offset + 5));
      io.write(&byte, 1);
    }();
  MPI_Barrier(MPI_COMM_WORLD);
}

class CheckpointSlices : public ::testing::Test {
 protected:
  void SetUp() override {
    MPI_Comm_size(MPI_COMM_WORLD, &world_);
    MPI_Comm_rank(MPI_COMM_WORLD, &rank_);
    scratch_ = ddem::test::scratch_dir("checkpoint_slices");
    sc_ = ddem::parse_scenario(ddem::test::source_path("tests/data/plate_crush.yaml"),
                               {"time.end=6.0e-5"});
  }
  // A checkpoint of step `steps` written on all ranks.
  std::string written(const std::string& name, std::int64_t steps) {
    const std::string path = scratch_ + "/" + name;
    ddem::Simulation sim(MPI_COMM_WORLD, sc_);
    advance(sim, steps);
    ddem::write_checkpoint(MPI_COMM_WORLD, path, sim.checkpoint_state());
    return path;
  }
  int world_ = 1, rank_ = 0;
  std::string scratch_;
  ddem::Scenario sc_;
};

TEST_F(CheckpointSlices, RestartFromSlicesOnAnotherRankCountIsBitwiseIdentical) {
  std::vector<unsigned char> reference;
  {
    ddem::Simulation sim(MPI_COMM_WORLD, sc_);
    advance(sim, kSteps);
    reference = state_bytes(sim, MPI_COMM_WORLD, scratch_ + "/reference_state.h5");
  }
  std::vector<std::pair<int, int>> cases = {{1, 1}};
  if (world_ >= 2) cases = {{1, 2}, {2, 1}};
  if (world_ >= 4) cases = {{1, 3}, {4, 2}, {3, 4}};
  for (const auto& [from, to] : cases) {
    SCOPED_TRACE("checkpoint on " + std::to_string(from) + " rank(s), slices read on " +
                 std::to_string(to));
    const std::string ck =
        scratch_ + "/ck_" + std::to_string(from) + "_" + std::to_string(to) + ".h5";
    if (MPI_Comm c = first_ranks(from); c != MPI_COMM_NULL) {
      ddem::Simulation sim(c, sc_);
      advance(sim, kCheckpoint);
      ddem::write_checkpoint(c, ck, sim.checkpoint_state());
      MPI_Comm_free(&c);
    }
    MPI_Barrier(MPI_COMM_WORLD);
    std::vector<unsigned char> resumed;
    if (MPI_Comm c = first_ranks(to); c != MPI_COMM_NULL) {
      int r = 0;
      MPI_Comm_rank(c, &r);
      const ddem::CheckpointData data = ddem::read_checkpoint_slice(c, ck);
      // This rank holds its block of ids and nothing more.
      const std::int64_t n = data.n_particles, begin = n * r / to, end = n * (r + 1) / to;
      EXPECT_EQ(data.first_id, begin);
      EXPECT_EQ(data.particles.size(), static_cast<std::size_t>(end - begin));
      for (std::size_t i = 0; i < data.particles.size(); ++i)
        EXPECT_EQ(data.particles.gid[i], begin + static_cast<std::int64_t>(i));
      for (const ddem::ContactRecord& k : data.contacts)
        EXPECT_TRUE((k.gid_a >= begin && k.gid_a < end) || (k.gid_b >= begin && k.gid_b < end));
      ddem::Simulation sim(c, sc_, data);
      EXPECT_EQ(sim.step_count(), kCheckpoint);
      advance(sim, kSteps);
      resumed = state_bytes(sim, c, scratch_ + "/resumed_state.h5");
      MPI_Comm_free(&c);
    }
    if (rank_ == 0) {
      // EXPECT, not ASSERT: every rank must reach the barrier below.
      EXPECT_EQ(resumed.size(), reference.size());
      EXPECT_TRUE(resumed.size() == reference.size() &&
                  std::memcmp(resumed.data(), reference.data(), reference.size()) == 0)
          << "the restarted run's state differs from the uninterrupted run's";
    }
    MPI_Barrier(MPI_COMM_WORLD);
  }
}

TEST_F(CheckpointSlices, AFlippedByteInAnyDatasetIsRefusedNamingIt) {
  const std::string good = written("good.h5", 40);
  EXPECT_EQ(slice_error(good), "(no error)");
  const char* datasets[] = {
      "scenario",     "particles/mass", "particles/x",  "particles/torque", "particles/strain",
      "particles/id", "particles/fix",  "contacts/ids", "contacts/f_te",    "wall_springs/spring"};
  for (const char* name : datasets) {
    SCOPED_TRACE(name);
    const std::string bad = scratch_ + "/flipped.h5";
    flip_byte(good, bad, name, rank_);
    const std::string m = slice_error(bad);
    EXPECT_NE(m.find(bad), std::string::npos) << m;
    EXPECT_NE(m.find(std::string("dataset '") + name + "'"), std::string::npos) << m;
    EXPECT_NE(m.find("checksum"), std::string::npos) << m;
  }
}

TEST_F(CheckpointSlices, NanPositionsAndRepeatedIdsAreDamagedFiles) {
  ddem::Simulation sim(MPI_COMM_WORLD, sc_);
  advance(sim, 10);
  const int last = world_ - 1;  // the rank that damages its rows (whoever finds it, one message)
  {
    ddem::CheckpointData d = sim.checkpoint_state();
    if (rank_ == last && d.particles.n_owned > 0)
      d.particles.x[0].y = std::numeric_limits<double>::quiet_NaN();
    const std::string path = scratch_ + "/nan.h5";
    ddem::write_checkpoint(MPI_COMM_WORLD, path, d);  // a valid checksum over a NaN
    const std::string m = slice_error(path);
    EXPECT_NE(m.find(path), std::string::npos) << m;
    EXPECT_NE(m.find("dataset 'particles/x' row"), std::string::npos) << m;
    EXPECT_NE(m.find("non-finite"), std::string::npos) << m;
  }
  {
    ddem::CheckpointData d = sim.checkpoint_state();
    if (rank_ == last && d.particles.n_owned > 1) d.particles.gid[1] = d.particles.gid[0];
    const std::string path = scratch_ + "/repeated.h5";
    ddem::write_checkpoint(MPI_COMM_WORLD, path, d);
    const std::string m = slice_error(path);
    EXPECT_NE(m.find("not a permutation"), std::string::npos) << m;
    EXPECT_NE(m.find("repeats id"), std::string::npos) << m;
  }
}

TEST_F(CheckpointSlices, AStoredScenarioThatDoesNotMatchTheStateIsRefused) {
  const std::string ck = written("match.h5", 10);
  const ddem::CheckpointData data = ddem::read_checkpoint_slice(MPI_COMM_WORLD, ck);
  ddem::Scenario other =
      ddem::parse_scenario(ddem::test::source_path("tests/data/plate_crush.yaml"),
                           {"time.end=6.0e-5", "specimen.lattice.counts=[5, 4, 8]"});
  try {
    ddem::Simulation sim(MPI_COMM_WORLD, other, data);
    ADD_FAILURE() << "a 160-particle lattice accepted for a 140-particle state";
  } catch (const ddem::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("does not match the stored state"), std::string::npos)
        << e.what();
  }
}

}  // namespace
