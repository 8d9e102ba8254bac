// Uniaxial compression of a small bonded random packing (paper Section 5.2): the macroscopic
// Poisson's ratio and Young's modulus of rigid (DEM) and deformable (DDEM) particles, and the
// similarity of the dimensionless stress-strain curve (Figure 26). Measured values are printed.
#include <gtest/gtest.h>
#include <mpi.h>

#include <cmath>
#include <cstdio>
#include <map>
#include <string>

#include "compression_support.hpp"
#include "ddem/io/scenario.hpp"
#include "ddem/run/runner.hpp"

namespace {

using ddem::test::CompressionCase;
using ddem::test::CompressionResult;

CompressionResult run_case(const std::string& name, const CompressionCase& c) {
  static std::map<std::string, CompressionResult> cache;
  if (auto it = cache.find(name); it != cache.end()) return it->second;
  const std::string out = ddem::test::scratch_dir("compression_" + name);
  const ddem::Scenario sc =
      ddem::parse_scenario_text(ddem::test::compression_scenario(c, out), name + ".yaml");
  const ddem::RunResult r = ddem::run_scenario(MPI_COMM_WORLD, sc, true);
  EXPECT_EQ(r.exit_code, 0) << name;
  CompressionResult res = ddem::test::elastic_fit(out);
  std::printf("[ measured ] %-12s E %.4e Pa (Bagi, r %.6f), E %.4e Pa (plate), nu %.4f\n",
              name.c_str(), res.bagi.E, res.bagi.stress_strain.correlation, res.plate.E,
              res.bagi.nu);
  return cache[name] = res;
}

CompressionCase rigid() {
  CompressionCase c;
  c.deformable = false;
  return c;
}
CompressionCase deformable(double E_p, double nu_p) {
  CompressionCase c;
  c.E_p = E_p;
  c.nu_p = nu_p;
  return c;
}

TEST(Compression, StressStrainIsLinearAndAveragedStressIsForceOverArea) {
  for (const auto& [name, c] :
       {std::pair{"rigid", rigid()}, std::pair{"nu_p_0.25", deformable(7e10, 0.25)}}) {
    const CompressionResult r = run_case(name, c);
    EXPECT_GT(r.bagi.stress_strain.correlation, 0.999) << name;
    const double s = r.table.at("stress_plate").back(), a = r.table.at("stress_avg").back();
    EXPECT_NEAR(a / s, 1.0, 0.02) << name;
  }
}

// Section 5.2: at nu_p = 0.25 the DDEM particles' lateral deformation leaves the macroscopic
// Poisson's ratio of rigid particles; larger nu_p raise it, smaller lower it (Figure 22).
TEST(Compression, PoissonRatioFollowsTheParticlePoissonRatio) {
  const double nu_rigid = run_case("rigid", rigid()).bagi.nu;
  const double nu_25 = run_case("nu_p_0.25", deformable(7e10, 0.25)).bagi.nu;
  const double nu_05 = run_case("nu_p_0.05", deformable(7e10, 0.05)).bagi.nu;
  const double nu_45 = run_case("nu_p_0.45", deformable(7e10, 0.45)).bagi.nu;
  EXPECT_NEAR(nu_25, nu_rigid, 0.01);
  EXPECT_GT(nu_45, nu_rigid);
  EXPECT_LT(nu_05, nu_rigid);
  EXPECT_GT(nu_45, nu_25);
  EXPECT_LT(nu_05, nu_25);
}

// Deformable particles add compliance in series with the contacts: E below the rigid one,
// approaching it as E_p grows (Figure 23).
TEST(Compression, DeformableModulusBelowRigidAndApproachesIt) {
  const double e_rigid = run_case("rigid", rigid()).bagi.E;
  const double e_70 = run_case("nu_p_0.25", deformable(7e10, 0.25)).bagi.E;
  const double e_700 = run_case("E_p_7e11", deformable(7e11, 0.25)).bagi.E;
  EXPECT_LT(e_70, e_rigid);
  EXPECT_LT(e_700, e_rigid);
  EXPECT_GT(e_700, e_70);
  EXPECT_LT(e_rigid - e_700, 0.25 * (e_rigid - e_70));
}

// Figure 25-26: E_p, k_n (and the wall stiffness) scaled by 1/10 with the density kept, and the
// loading time stretched by sqrt(10) so that inertia scales alike: sigma rho / k_n against the
// strain is the same curve.
TEST(Compression, DimensionlessCurveIsInvariantUnderScaling) {
  const CompressionResult a = run_case("nu_p_0.25", deformable(7e10, 0.25));
  CompressionCase c = deformable(7e10, 0.25);
  c.scale = 0.1;
  const CompressionResult b = run_case("scaled_0.1", c);
  const auto& sa = a.table.at("stress_plate");
  const auto& sb = b.table.at("stress_plate");
  const auto& ea = a.table.at("strain_plate");
  const auto& eb = b.table.at("strain_plate");
  ASSERT_GT(sa.size(), 10u);
  double worst = 0;
  // Compare at the second half of the samples (quasi-static), interpolating b at a's strains.
  std::size_t j = 1;
  for (std::size_t i = sa.size() / 2; i < sa.size(); ++i) {
    while (j + 1 < eb.size() && eb[j] < ea[i]) ++j;
    const double t = (ea[i] - eb[j - 1]) / (eb[j] - eb[j - 1]);
    const double sb_i = sb[j - 1] + t * (sb[j] - sb[j - 1]);
    const double da = sa[i] * 1e-3 / 3.136e7, db = sb_i * 1e-3 / (0.1 * 3.136e7);
    worst = std::max(worst, std::abs(db / da - 1));
  }
  std::printf("[ measured ] similarity: max |dimensionless stress ratio - 1| = %.3e\n", worst);
  EXPECT_LT(worst, 0.01);
  EXPECT_NEAR(b.bagi.E / a.bagi.E, 0.1, 0.001);
}

}  // namespace
