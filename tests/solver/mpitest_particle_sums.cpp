// The particles' contact count, and for rigid particles their stress, are formed only on the
// steps whose outputs read them (Simulation::tally_on_request, request_tally). The motion must
// not notice, and every step that asks for them must get the values a run that forms them at
// every step has, bit for bit: through the Simulation (on request, and on a step whose reduction
// decides a checkpoint), and through the runner's snapshots and checkpoints.
#include <gtest/gtest.h>
#include <mpi.h>

#include <cstring>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "ddem/run/runner.hpp"
#include "ddem/solver/simulation.hpp"
#include "hdf5_rows.hpp"
#include "mpi_support.hpp"
#include "test_paths.hpp"
#include "test_scenarios.hpp"

namespace {

// The shared bonded lattice on a frictional floor (the walls add to both sums as well), pushed
// until bonds break.
ddem::Scenario lattice(bool deformable, const std::vector<std::string>& extra = {}) {
  std::vector<std::string> overrides = {std::string("material.deformable=") +
                                        (deformable ? "true" : "false")};
  overrides.insert(overrides.end(), extra.begin(), extra.end());
  return ddem::parse_scenario_text(ddem::test::bonded_lattice_yaml({.floor = true}),
                                   "particle_sums.yaml", overrides);
}

// gid -> the raw bits of x, (x, v, w), the stress or the contact count of every owned particle,
// on rank 0 (the other ranks' maps are empty).
enum class Fields { position, motion, stress, count };
std::map<long long, std::vector<double>> collect(const ddem::Simulation& sim, Fields f) {
  const ddem::ParticleStore& p = sim.particles();
  constexpr std::size_t width = 10;  // gid and up to nine values
  std::vector<double> mine;
  for (std::size_t i = 0; i < p.n_owned; ++i) {
    double row[width] = {};
    const long long g = p.gid[i];
    std::memcpy(&row[0], &g, sizeof g);
    if (f == Fields::position) {
      const ddem::Vec3 x = p.x[i];
      const double values[3] = {x.x, x.y, x.z};
      std::copy(values, values + 3, row + 1);
    } else if (f == Fields::motion) {
      const ddem::Vec3 x = p.x[i], v = p.v[i], w = p.w[i];
      const double values[9] = {x.x, x.y, x.z, v.x, v.y, v.z, w.x, w.y, w.z};
      std::copy(values, values + 9, row + 1);
    } else if (f == Fields::stress) {
      const ddem::Sym3 s = p.stress[i];
      const double values[6] = {s.xx, s.yy, s.zz, s.xy, s.yz, s.xz};
      std::copy(values, values + 6, row + 1);
    } else {
      row[1] = static_cast<double>(p.n_contacts[i]);
    }
    mine.insert(mine.end(), row, row + width);
  }
  const std::vector<double> all = ddem::test::gather_on_root(mine, MPI_COMM_WORLD);
  std::map<long long, std::vector<double>> out;
  for (std::size_t k = 0; k + width <= all.size(); k += width) {
    long long g;
    std::memcpy(&g, &all[k], sizeof g);
    out[g] = std::vector<double>(all.begin() + static_cast<std::ptrdiff_t>(k + 1),
                                 all.begin() + static_cast<std::ptrdiff_t>(k + width));
  }
  return out;
}

bool bitwise_equal(const std::map<long long, std::vector<double>>& a,
                   const std::map<long long, std::vector<double>>& b) {
  if (a.size() != b.size()) return false;
  for (const auto& [gid, values] : a) {
    const auto it = b.find(gid);
    if (it == b.end() ||
        std::memcmp(values.data(), it->second.data(), values.size() * sizeof(double)) != 0)
      return false;
  }
  return true;
}

// Every step on request against every step always: the positions are the same at every step,
// the velocities and the sums on the steps that ask (some by a checkpoint request, which the
// step's reduction decides; the other steps leave their second half kick to the next step), a
// deformable run's stress at every step; a rigid run's steps that do not ask leave its stress
// stale. To the scenario's end, where bonds have broken. The verdicts are rank 0's, shared, so
// that a failed assertion stops every rank.
void expect_sums_on_request(bool deformable) {
  const ddem::Scenario sc = lattice(deformable);
  ddem::Simulation always(MPI_COMM_WORLD, sc), on_request(MPI_COMM_WORLD, sc);
  on_request.tally_on_request();
  bool stale_seen = false;
  for (int s = 1; always.time() < sc.time.end; ++s) {
    const bool asked = s % 37 == 0, checkpoint = s % 101 == 0;
    if (asked) on_request.request_tally();
    if (checkpoint) on_request.post_request(ddem::Simulation::request_checkpoint);
    always.step();
    on_request.step();
    ASSERT_FALSE(always.unstable()) << always.instability_message();
    const Fields moved = asked || checkpoint ? Fields::motion : Fields::position;
    int same_motion = bitwise_equal(collect(always, moved), collect(on_request, moved)) ? 1 : 0;
    MPI_Bcast(&same_motion, 1, MPI_INT, 0, MPI_COMM_WORLD);
    ASSERT_TRUE(same_motion) << "the motion changed at step " << s;
    const bool same_stress =
        bitwise_equal(collect(always, Fields::stress), collect(on_request, Fields::stress));
    const bool same_count =
        bitwise_equal(collect(always, Fields::count), collect(on_request, Fields::count));
    if (ddem::test::rank_of() != 0) continue;
    const char* why = asked ? " (requested)" : checkpoint ? " (checkpoint)" : "";
    if (asked || checkpoint) {
      EXPECT_TRUE(same_stress && same_count) << "step " << s << why;
    } else if (deformable) {
      EXPECT_TRUE(same_stress) << "a deformable run's stress at step " << s;
    } else {
      stale_seen = stale_seen || !same_stress;
    }
  }
  if (ddem::test::rank_of() == 0 && !deformable) {
    EXPECT_TRUE(stale_seen) << "the steps without a request should skip the rigid stress";
  }
  EXPECT_GT(always.diagnostics().bonds_broken, 0) << "the load is meant to break bonds";
}

// The energy check of a step left without its second half kick is made from the energy the next
// step's pass forms: a lagged run beyond its limit (the Section 5.1 specimen at c (1 + nu_p) =
// 3) must stop at the same step, with the same message (its energy and budget), either way.
TEST(ParticleSums, ADivergingRunStopsAtTheSameStepOnRequest) {
  constexpr double kPi = 3.14159265358979323846, kn = 1e8, rho = 1e-3;
  const ddem::Scenario sc =
      ddem::parse_scenario(ddem::test::source_path("examples/simple_cubic/deformable_E2.0e11.yaml"),
                           {"material.E_p=" + ddem::test::exact(3 * kn * 1.33 / (kPi * rho * 3.0)),
                            "specimen.lattice.counts=[3, 3, 6]"});
  ddem::Simulation always(MPI_COMM_WORLD, sc), on_request(MPI_COMM_WORLD, sc);
  on_request.tally_on_request();
  for (int s = 1; s < 20000 && !always.unstable(); ++s) {
    if (s % 37 == 0) on_request.request_tally();
    always.step();
    on_request.step();
    ASSERT_EQ(on_request.unstable(), always.unstable()) << "step " << s;
  }
  ASSERT_TRUE(always.unstable()) << "beyond the lagged limit the run is meant to diverge";
  EXPECT_EQ(on_request.step_count(), always.step_count());
  EXPECT_EQ(on_request.instability_message(), always.instability_message());
}

TEST(ParticleSums, RigidSumsOnRequestEqualThoseOfEveryStep) { expect_sums_on_request(false); }

TEST(ParticleSums, DeformableSumsOnRequestEqualThoseOfEveryStep) { expect_sums_on_request(true); }

// Through the runner: series rows every step (the sums formed at every step) against a row at
// the end only; the snapshots (every 7 steps) and the last checkpoint (every 25 steps, none at
// the end: step 150 of 154) hold the same stress and contact counts.
void expect_runner_outputs_hold_their_steps_sums(bool deformable) {
  const std::string dir =
      ddem::test::scratch_dir(std::string("particle_sums_") + (deformable ? "ddem" : "rigid"));
  const std::vector<std::string> common = {"output.snapshot_every=7", "time.end=1.0e-5",
                                           "checkpoint.every=25", "checkpoint.at_end=false"};
  auto run = [&](const std::string& name, const std::string& series_every) {
    std::vector<std::string> o = common;
    o.push_back("output.directory=" + dir + "/" + name);
    o.push_back("output.series_every=" + series_every);
    const ddem::Scenario sc = lattice(deformable, o);
    ASSERT_EQ(ddem::run_scenario(MPI_COMM_WORLD, sc, true).exit_code, 0);
  };
  run("every_step", "1");
  run("at_the_end", "100000000");
  if (ddem::test::rank_of() != 0) return;
  int compared = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir + "/every_step/snapshots")) {
    const std::string file = e.path().filename().string();
    if (e.path().extension() != ".h5") continue;
    const std::string other = dir + "/at_the_end/snapshots/" + file;
    ASSERT_TRUE(std::filesystem::exists(other)) << other;
    for (const char* name : {"stress", "contacts", "position", "velocity"})
      EXPECT_EQ(ddem::test::rows_by_id(e.path().string(), "", name),
                ddem::test::rows_by_id(other, "", name))
          << name << " in " << file;
    ++compared;
  }
  EXPECT_GE(compared, 3) << "snapshots to compare";
  for (const char* name : {"stress", "n_contacts", "x", "v"})
    EXPECT_EQ(ddem::test::rows_by_id(dir + "/every_step/checkpoint.h5", "particles/", name),
              ddem::test::rows_by_id(dir + "/at_the_end/checkpoint.h5", "particles/", name))
        << name << " in the checkpoint";
}

TEST(ParticleSums, RunnerOutputsHoldTheSumsOfTheirStepsRigid) {
  expect_runner_outputs_hold_their_steps_sums(false);
}

TEST(ParticleSums, RunnerOutputsHoldTheSumsOfTheirStepsDeformable) {
  expect_runner_outputs_hold_their_steps_sums(true);
}

}  // namespace
