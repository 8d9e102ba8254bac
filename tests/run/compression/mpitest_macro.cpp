// The `macro` section of a run: macro.csv does not depend on the rank count (Bagi strain bit
// for bit up to the dynamics' round-off, stresses up to the reduction order) and has the
// paper's signs. F/A against the averaged stress is checked quasi-statically in
// test_compression; this run is early in the loading (base/plate force -10%, F/A -3.5%).
#include <gtest/gtest.h>
#include <mpi.h>

#include <cmath>
#include <cstdio>
#include <string>

#include "compression_support.hpp"
#include "ddem/io/scenario.hpp"
#include "ddem/run/runner.hpp"
#include "mpi_support.hpp"

namespace {

using ddem::test::rank_of;

TEST(MacroRecord, IndependentOfTheRankCountWithCompressionPositive) {
  ddem::test::CompressionCase c;  // deformable, E_p = 7e10 Pa, nu_p = 0.25
  // Short (1e4 steps): a one-rank reference runs on rank 0 while the other ranks wait.
  c.end = 2.0e-5;
  int size = 1;
  MPI_Comm_size(MPI_COMM_WORLD, &size);
  const std::string out_all = ddem::test::scratch_dir("macro_np" + std::to_string(size));
  const ddem::Scenario sc_all =
      ddem::parse_scenario_text(ddem::test::compression_scenario(c, out_all), "macro.yaml");
  ASSERT_EQ(ddem::run_scenario(MPI_COMM_WORLD, sc_all, true).exit_code, 0);
  // scratch_dir is collective: every rank makes the reference directory before rank 0 alone
  // runs the one-rank reference.
  const std::string out_one = ddem::test::scratch_dir("macro_ref");
  if (rank_of(MPI_COMM_WORLD) != 0) return;
  const auto all = ddem::test::read_macro_csv(out_all + "/macro.csv");
  const auto& sp = all.at("stress_plate");
  const auto& sa = all.at("stress_avg");
  ASSERT_GT(sp.size(), 10u);
  const double rel = sa.back() / sp.back() - 1;
  std::printf(
      "[ measured ] averaged / plate stress - 1 = %.4f at strain %.3e; base / plate force "
      "- 1 = %.2e\n",
      rel, all.at("strain_plate").back(),
      all.at("force_base").back() / all.at("force_plate").back() - 1);
  EXPECT_GT(sp.back(), 0);                       // compression positive
  EXPECT_GT(all.at("strain_axial").back(), 0);   // compression positive
  EXPECT_LT(all.at("strain_radial").back(), 0);  // lateral expansion
  if (size == 1) return;

  const ddem::Scenario sc_one =
      ddem::parse_scenario_text(ddem::test::compression_scenario(c, out_one), "macro.yaml");
  ASSERT_EQ(ddem::run_scenario(MPI_COMM_SELF, sc_one, true).exit_code, 0);
  const auto one = ddem::test::read_macro_csv(out_one + "/macro.csv");
  ASSERT_EQ(one.at("time").size(), sp.size());
  for (const char* col : {"stress_plate", "stress_avg", "stress_avg_pp", "strain_plate",
                          "strain_axial", "strain_radial", "force_base"}) {
    const double ref = one.at(col).back(), got = all.at(col).back();
    EXPECT_NEAR(got, ref, 1e-8 * std::abs(ref)) << col << " on " << size << " ranks vs 1";
  }
}

}  // namespace
