// Checkpoint and restart: a run checkpointed on a ranks and continued on b ranks ends in
// exactly the same bits as the uninterrupted run, for (a, b) = (1, 2), (2, 4), (4, 1) and the
// others the launch size allows (sub-communicators of MPI_COMM_WORLD). Damaged, foreign and
// missing checkpoint files give an InputError naming the file.
#include <gtest/gtest.h>
#include <mpi.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>
#include <vector>

#include "ddem/io/checkpoint.hpp"
#include "ddem/io/output.hpp"
#include "ddem/io/scenario.hpp"
#include "ddem/solver/simulation.hpp"
#include "sim_probe.hpp"
#include "test_paths.hpp"

namespace {

constexpr std::int64_t kSteps = 900;       // total steps of every run
constexpr std::int64_t kCheckpoint = 430;  // the step the interrupted runs stop at

// The complete state on rank 0 of comm, in id order: every particle field and every contact
// history, as raw bytes (exact comparison).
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
  const ddem::ParticleStore& p = d.particles;
  const std::size_t n = p.size();
  add(p.x.data(), n * sizeof(ddem::Vec3));
  add(p.v.data(), n * sizeof(ddem::Vec3));
  add(p.w.data(), n * sizeof(ddem::Vec3));
  add(p.force.data(), n * sizeof(ddem::Vec3));
  add(p.torque.data(), n * sizeof(ddem::Vec3));
  add(p.strain.data(), n * sizeof(ddem::Sym3));
  add(p.stress.data(), n * sizeof(ddem::Sym3));
  add(p.n_broken.data(), n * sizeof(std::int32_t));
  for (const ddem::ContactRecord& c : d.contacts) {
    add(&c.gid_a, sizeof c.gid_a);
    add(&c.gid_b, sizeof c.gid_b);
    add(&c.state, sizeof c.state);
    add(&c.d0, sizeof c.d0);
    add(&c.f_te, sizeof c.f_te);
  }
  for (const ddem::WallSpringRecord& s : d.wall_springs) {
    add(&s.gid, sizeof s.gid);
    add(&s.spring, sizeof s.spring);
  }
  add(&d.time, sizeof d.time);
  add(&d.bonds_broken, sizeof d.bonds_broken);
  // Not d.energy_input: a sum over ranks, whose rounding depends on the rank count (it only
  // feeds the instability check).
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

class Checkpoint : public ::testing::Test {
 protected:
  void SetUp() override {
    MPI_Comm_size(MPI_COMM_WORLD, &world_);
    MPI_Comm_rank(MPI_COMM_WORLD, &rank_);
    scratch_ = ddem::test::scratch_dir("checkpoint");
    sc_ = ddem::parse_scenario(ddem::test::source_path("tests/data/plate_crush.yaml"),
                               {"time.end=6.0e-5"});
  }
  int world_ = 1, rank_ = 0;
  std::string scratch_;
  ddem::Scenario sc_;
};

TEST_F(Checkpoint, RestartOnAnotherRankCountIsBitwiseIdentical) {
  // The uninterrupted reference, on all ranks.
  std::vector<unsigned char> reference;
  {
    ddem::Simulation sim(MPI_COMM_WORLD, sc_);
    advance(sim, kSteps);
    reference = state_bytes(sim, MPI_COMM_WORLD, scratch_ + "/reference_state.h5");
  }
  std::vector<std::pair<int, int>> cases = {{1, 1}};
  if (world_ >= 2) cases = {{1, 2}, {2, 1}};
  if (world_ >= 4) cases = {{1, 2}, {2, 4}, {4, 1}};
  for (const auto& [from, to] : cases) {
    SCOPED_TRACE("checkpoint on " + std::to_string(from) + " rank(s), restart on " +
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
    std::int64_t broken_at_checkpoint = 0;
    if (MPI_Comm c = first_ranks(to); c != MPI_COMM_NULL) {
      const ddem::CheckpointData data = ddem::read_checkpoint(ck);
      EXPECT_EQ(data.step, kCheckpoint);
      EXPECT_EQ(data.ranks, from);
      broken_at_checkpoint = data.bonds_broken;
      ddem::Simulation sim(c, sc_, data);
      EXPECT_EQ(sim.step_count(), kCheckpoint);
      advance(sim, kSteps);
      resumed = state_bytes(sim, c, scratch_ + "/resumed_state.h5");
      MPI_Comm_free(&c);
    }
    if (rank_ == 0) {
      ASSERT_EQ(resumed.size(), reference.size());
      EXPECT_TRUE(std::memcmp(resumed.data(), reference.data(), reference.size()) == 0)
          << "the restarted run's state differs from the uninterrupted run's";
      // The run exercises what a checkpoint must carry: bonds broken before and after it.
      EXPECT_GT(broken_at_checkpoint, 0);
    }
    MPI_Barrier(MPI_COMM_WORLD);
  }
}

TEST_F(Checkpoint, ConvergedSchemeRestartsToRoundOff) {
  // The converged scheme's reductions (SNES norms) depend on the decomposition, so the
  // promise is agreement to round-off, not bits.
  ddem::Scenario sc = ddem::parse_scenario(ddem::test::source_path("tests/data/plate_crush.yaml"),
                                           {"scheme=converged", "time.end=2.0e-5"});
  std::vector<double> ref_x;
  auto positions = [](const ddem::Simulation& sim) { return ddem::test::positions_by_gid(sim); };

  {
    ddem::Simulation sim(MPI_COMM_WORLD, sc);
    advance(sim, 200);
    ref_x = positions(sim);
  }
  const std::string ck = scratch_ + "/converged.h5";
  {
    ddem::Simulation sim(MPI_COMM_WORLD, sc);
    advance(sim, 90);
    ddem::write_checkpoint(MPI_COMM_WORLD, ck, sim.checkpoint_state());
  }
  ddem::Simulation sim(MPI_COMM_WORLD, sc, ddem::read_checkpoint(ck));
  advance(sim, 200);
  const std::vector<double> x = positions(sim);
  double worst = 0;
  for (std::size_t k = 0; k < x.size(); ++k) worst = std::max(worst, std::abs(x[k] - ref_x[k]));
  EXPECT_LT(worst, 1e-12) << "m, largest position difference (radius 1e-3 m)";
  // The converged run continued with the lagged scheme (a restart may switch): the switch is
  // recorded, no strain solve runs, and the run goes on from the checkpoint's state, so at step
  // 200 it lies between the two schemes' runs: nearer the converged run than the lagged run
  // from t = 0 is, and nearer that lagged run than the converged one is.
  ddem::Scenario lagged = sc;
  lagged.scheme = ddem::Scheme::lagged;
  ddem::Simulation switched(MPI_COMM_WORLD, lagged, ddem::read_checkpoint(ck));
  EXPECT_EQ(switched.scheme_choice().switched_from, "converged");
  EXPECT_EQ(switched.scheme_choice().switched_at_step, 90);
  advance(switched, 200);
  EXPECT_EQ(switched.solver_function_evals_total(), 0);
  std::vector<double> lagged_x;
  {
    ddem::Simulation sim(MPI_COMM_WORLD, lagged);
    advance(sim, 200);
    lagged_x = positions(sim);
  }
  const std::vector<double> xs = positions(switched);
  auto distance = [](const std::vector<double>& a, const std::vector<double>& b) {
    double d = 0;
    for (std::size_t k = 0; k < a.size(); ++k) d = std::max(d, std::abs(a[k] - b[k]));
    return d;
  };
  const double schemes = distance(lagged_x, ref_x);
  std::printf(
      "at step 200: lagged - converged %.3e m, switched - converged %.3e m, "
      "switched - lagged %.3e m\n",
      schemes, distance(xs, ref_x), distance(xs, lagged_x));
  EXPECT_GT(schemes, 0.0);
  EXPECT_LT(distance(xs, ref_x), schemes);
  EXPECT_LT(distance(xs, lagged_x), schemes);
}

TEST_F(Checkpoint, DamagedForeignAndMissingFilesAreInputErrors) {
  const std::string good = scratch_ + "/good.h5";
  {
    ddem::Simulation sim(MPI_COMM_WORLD, sc_);
    advance(sim, 20);
    ddem::write_checkpoint(MPI_COMM_WORLD, good, sim.checkpoint_state());
    ddem::SnapshotWriter snaps(MPI_COMM_WORLD, scratch_ + "/foreign");
    snaps.write(sim.particles(), sim.time(), sim.step_count());
  }
  EXPECT_FALSE(std::filesystem::exists(good + ".tmp")) << "the temporary file must be renamed";
  const std::string truncated = scratch_ + "/truncated_r" + std::to_string(rank_) + ".h5";
  const std::string text = scratch_ + "/text_r" + std::to_string(rank_) + ".h5";
  {
    std::ifstream in(good, std::ios::binary);
    std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    ASSERT_GT(bytes.size(), 4096u);
    std::ofstream(truncated, std::ios::binary).write(bytes.data(), bytes.size() / 2);
    std::ofstream(text) << "x,y,z,radius\n0,0,0,1\n";
  }
  auto message_of = [](const std::string& path) -> std::string {
    try {
      ddem::read_checkpoint(path);
    } catch (const ddem::InputError& e) {
      return e.what();
    }
    return "(no error)";
  };
  const std::string m_trunc = message_of(truncated);
  EXPECT_NE(m_trunc.find(truncated), std::string::npos) << m_trunc;
  EXPECT_NE(m_trunc.find("truncated"), std::string::npos) << m_trunc;
  const std::string m_text = message_of(text);
  EXPECT_NE(m_text.find("is not an HDF5 file"), std::string::npos) << m_text;
  const std::string m_foreign = message_of(scratch_ + "/foreign/snapshots/snap_000000020.h5");
  EXPECT_NE(m_foreign.find("not a ddem checkpoint"), std::string::npos) << m_foreign;
  const std::string m_missing = message_of(scratch_ + "/nowhere.h5");
  EXPECT_NE(m_missing.find("does not exist"), std::string::npos) << m_missing;
  EXPECT_EQ(ddem::read_checkpoint(good).step, 20);
}

}  // namespace
