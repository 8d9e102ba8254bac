// The bond failure log (broken_bonds.h5 and its XDMF index): every breakage recorded once, with
// a mode and bond forces that satisfy Eq. 20-21; the same table on any number of ranks; carried
// through a checkpoint and restart without loss or duplicate.
#include <gtest/gtest.h>
#include <mpi.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "ddem/io/checkpoint.hpp"
#include "ddem/io/scenario.hpp"
#include "ddem/run/runner.hpp"
#include "io/hdf5_io.hpp"
#include "mpi_support.hpp"
#include "test_paths.hpp"
#include "test_scenarios.hpp"

namespace {

namespace fs = std::filesystem;

using ddem::test::rank_of;

// The shared bonded lattice (tests/support/test_scenarios.hpp), torn by its skewed load: tensile
// and shear failures.
ddem::Scenario scenario(const std::string& dir, const std::vector<std::string>& extra = {}) {
  std::vector<std::string> o = {"output.snapshot_every=40", "output.progress=false",
                                "output.directory=\"" + dir + "\""};
  o.insert(o.end(), extra.begin(), extra.end());
  return ddem::parse_scenario_text(ddem::test::bonded_lattice_yaml(), "broken_bonds", o);
}

struct Log {
  std::vector<std::int64_t> step, id_a, id_b, frame_step, frame_count;
  std::vector<double> time, point, normal, fn, ft, frame_time;
  std::vector<std::int32_t> mode;
  std::int64_t n_events = 0;
};

Log read_log(const std::string& dir) {
  ddem::h5::Reader r(dir + "/broken_bonds.h5");
  Log l;
  std::size_t m = 0, rows = 0;
  l.step = r.int64s("step", 1, m);
  l.id_a = r.int64s("id_a", 1, rows);
  l.id_b = r.int64s("id_b", 1, rows);
  l.time = r.doubles("time", 1, rows);
  l.point = r.doubles("point", 3, rows);
  l.normal = r.doubles("normal", 3, rows);
  l.fn = r.doubles("normal_force", 1, rows);
  l.ft = r.doubles("shear_force", 1, rows);
  l.mode = r.int32s("mode", 1, rows);
  l.frame_step = r.int64s("frames/step", 1, rows);
  l.frame_count = r.int64s("frames/count", 1, rows);
  l.frame_time = r.doubles("frames/time", 1, rows);
  l.n_events = r.int64_attribute("n_events");
  return l;
}

bool operator==(const Log& a, const Log& b) {
  return a.step == b.step && a.id_a == b.id_a && a.id_b == b.id_b && a.time == b.time &&
         a.point == b.point && a.normal == b.normal && a.fn == b.fn && a.ft == b.ft &&
         a.mode == b.mode && a.frame_step == b.frame_step && a.frame_count == b.frame_count &&
         a.frame_time == b.frame_time && a.n_events == b.n_events;
}

TEST(BrokenBonds, EveryBreakageOnceWithItsCriterion) {
  const std::string dir = ddem::test::scratch_dir("broken_bonds_log");
  const ddem::RunResult res = ddem::run_scenario(MPI_COMM_WORLD, scenario(dir), true);
  ASSERT_EQ(res.exit_code, 0);
  if (rank_of(MPI_COMM_WORLD) != 0) return;
  const Log l = read_log(dir);
  const std::size_t m = l.step.size();
  ASSERT_GT(m, 20u) << "the scenario should break a good number of bonds";
  EXPECT_EQ(static_cast<std::int64_t>(m), res.final_state.bonds_broken);
  EXPECT_EQ(l.n_events, static_cast<std::int64_t>(m));
  std::vector<double> lo(3, 1e300), hi(3, -1e300);
  {
    ddem::h5::Reader snap(dir + "/snapshots/snap_000000000.h5");
    std::size_t n = 0;
    const auto x = snap.doubles("position", 3, n);
    for (std::size_t i = 0; i < n; ++i)
      for (int c = 0; c < 3; ++c)
        lo[c] = std::min(lo[c], x[3 * i + c]), hi[c] = std::max(hi[c], x[3 * i + c]);
  }
  int tensile = 0, shear = 0;
  for (std::size_t k = 0; k < m; ++k) {
    SCOPED_TRACE("event " + std::to_string(k));
    EXPECT_LT(l.id_a[k], l.id_b[k]);
    if (k > 0) {  // sorted by (step, id_a, id_b), each pair once
      const auto prev = std::tie(l.step[k - 1], l.id_a[k - 1], l.id_b[k - 1]);
      EXPECT_LT(prev, std::tie(l.step[k], l.id_a[k], l.id_b[k]));
    }
    EXPECT_GE(l.step[k], 1);
    EXPECT_GT(l.time[k], 0.0);
    EXPECT_LE(l.time[k], ddem::test::kLatticeEnd * (1 + 1e-9));
    const double nn = std::hypot(l.normal[3 * k], l.normal[3 * k + 1], l.normal[3 * k + 2]);
    EXPECT_NEAR(nn, 1.0, 1e-12);
    ASSERT_TRUE(l.mode[k] >= 1 && l.mode[k] <= 3) << l.mode[k];
    // Eq. 20-21: the criterion named is the one the bond forces meet (tension is fn < 0).
    EXPECT_EQ((l.mode[k] & 1) != 0, -l.fn[k] >= ddem::test::kLatticeNormalStrength)
        << "fn " << l.fn[k];
    EXPECT_EQ((l.mode[k] & 2) != 0, l.ft[k] >= ddem::test::kLatticeShearStrength * (1 - 1e-12))
        << "ft " << l.ft[k];
    tensile += (l.mode[k] & 1) != 0;
    shear += (l.mode[k] & 2) != 0;
    // The contact point lies within the specimen's initial bounding box, plus a radius.
    for (int c = 0; c < 3; ++c) {
      EXPECT_GT(l.point[3 * k + c], lo[c] - 1.1e-3);
      EXPECT_LT(l.point[3 * k + c], hi[c] + 1.1e-3);
    }
  }
  EXPECT_GT(tensile + shear, 0);
  // Frames: one per snapshot, growing counts, the last one every event.
  ASSERT_FALSE(l.frame_count.empty());
  EXPECT_TRUE(std::is_sorted(l.frame_count.begin(), l.frame_count.end()));
  EXPECT_TRUE(std::is_sorted(l.frame_step.begin(), l.frame_step.end()));
  EXPECT_EQ(l.frame_count.back(), static_cast<std::int64_t>(m));
  for (std::size_t f = 0; f < l.frame_step.size(); ++f) {
    const auto upto = std::count_if(l.step.begin(), l.step.end(),
                                    [&](std::int64_t s) { return s <= l.frame_step[f]; });
    EXPECT_EQ(l.frame_count[f], upto) << "frame " << f << " must show the events up to its step";
  }
  // The XDMF index: one grid per frame (empty ones too), each reading plain datasets of its own
  // (xdmf/step_<step>/...) that hold the first count rows of the table; no HyperSlab (the
  // Xdmf3 reader skips it).
  std::ifstream in(dir + "/broken_bonds.xdmf");
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string x = ss.str();
  std::size_t grids = 0;
  for (std::size_t p = x.find("GridType=\"Uniform\""); p != std::string::npos;
       p = x.find("GridType=\"Uniform\"", p + 1))
    ++grids;
  EXPECT_EQ(grids, l.frame_count.size());
  EXPECT_EQ(x.find("HyperSlab"), std::string::npos);
  ASSERT_EQ(l.frame_count.front(), 0) << "the frame at t = 0 shows no break";
  EXPECT_NE(x.find("NumberOfElements=\"0\""), std::string::npos);
  EXPECT_NE(x.find("NumberOfElements=\"" + std::to_string(m) + "\""), std::string::npos);
  ddem::h5::Reader r(dir + "/broken_bonds.h5");
  for (std::size_t f = 0; f < l.frame_step.size(); ++f) {
    const std::string g = "xdmf/step_" + std::to_string(l.frame_step[f]) + "/";
    EXPECT_NE(x.find("broken_bonds.h5:/" + g + "point<"), std::string::npos) << g;
    const auto c = static_cast<std::size_t>(l.frame_count[f]);
    std::size_t rows = 0;
    const auto point = r.doubles((g + "point").c_str(), 3, rows);
    ASSERT_EQ(rows, c) << g;
    EXPECT_TRUE(std::equal(point.begin(), point.end(), l.point.begin())) << g;
    const auto fn = r.doubles((g + "normal_force").c_str(), 1, rows);
    ASSERT_EQ(rows, c) << g;
    EXPECT_TRUE(std::equal(fn.begin(), fn.end(), l.fn.begin())) << g;
    const auto conn = r.int64s((g + "connectivity").c_str(), 1, rows);
    ASSERT_EQ(rows, c) << g;
    for (std::size_t k = 0; k < c; ++k) EXPECT_EQ(conn[k], static_cast<std::int64_t>(k));
  }
}

TEST(BrokenBonds, SameLogOnAnyNumberOfRanks) {
  const std::string all = ddem::test::scratch_dir("broken_bonds_all");
  const std::string one = ddem::test::scratch_dir("broken_bonds_one");  // collective
  ASSERT_EQ(ddem::run_scenario(MPI_COMM_WORLD, scenario(all), true).exit_code, 0);
  if (rank_of(MPI_COMM_WORLD) != 0) return;
  ASSERT_EQ(ddem::run_scenario(MPI_COMM_SELF, scenario(one), true).exit_code, 0);
  const Log a = read_log(all), b = read_log(one);
  EXPECT_GT(a.step.size(), 0u);
  EXPECT_TRUE(a == b) << "the broken-bond table differs between " << 1 << " rank and all ranks ("
                      << a.step.size() << " vs " << b.step.size() << " events)";
}

TEST(BrokenBonds, RestartContinuesTheLog) {
  const std::string whole = ddem::test::scratch_dir("broken_bonds_whole");
  const ddem::RunResult full = ddem::run_scenario(MPI_COMM_WORLD, scenario(whole), true);
  ASSERT_EQ(full.exit_code, 0);
  // The same run with one checkpoint half way, then continued from it in its own directory:
  // the log must drop what it had written after the checkpoint and not record it twice.
  const std::string split = ddem::test::scratch_dir("broken_bonds_split");
  const std::int64_t half = full.steps / 2 + 1;
  ASSERT_EQ(ddem::run_scenario(MPI_COMM_WORLD,
                               scenario(split, {"checkpoint.every=" + std::to_string(half),
                                                "checkpoint.at_end=false"}),
                               true)
                .exit_code,
            0);
  const ddem::CheckpointData ck = ddem::read_checkpoint(split + "/checkpoint.h5");
  ASSERT_EQ(ck.step, half);
  if (rank_of(MPI_COMM_WORLD) == 0) {
    const Log before = read_log(split);
    ASSERT_GT(std::count_if(before.step.begin(), before.step.end(),
                            [&](std::int64_t s) { return s > half; }),
              0)
        << "the test needs breakages after the checkpoint";
  }
  ddem::RunOptions o;
  o.quiet = true;
  o.handle_signals = false;
  o.restart = &ck;
  const ddem::Scenario rest = ddem::parse_scenario_text(ck.scenario_yaml, "checkpoint",
                                                        {"output.directory=\"" + split + "\""});
  ASSERT_EQ(ddem::run_scenario(MPI_COMM_WORLD, rest, o).exit_code, 0);
  if (rank_of(MPI_COMM_WORLD) != 0) return;
  const Log a = read_log(whole), b = read_log(split);
  EXPECT_GT(a.step.size(), 0u);
  // Frames differ (the split run has one at the checkpoint); the events must not, to the bit.
  EXPECT_EQ(a.step, b.step);
  EXPECT_EQ(a.id_a, b.id_a);
  EXPECT_EQ(a.id_b, b.id_b);
  EXPECT_EQ(a.mode, b.mode);
  EXPECT_EQ(a.time, b.time);
  EXPECT_EQ(a.point, b.point);
  EXPECT_EQ(a.normal, b.normal);
  EXPECT_EQ(a.fn, b.fn);
  EXPECT_EQ(a.ft, b.ft);
}

}  // namespace
