// The energy budget of the instability check (docs/scenario.md, `instability`).
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "ddem/solver/energy_monitor.hpp"

namespace {

ddem::MaterialSpec material() {
  ddem::MaterialSpec m;
  m.kn = 1e8;  // N/m
  return m;
}

TEST(EnergyMonitor, TheBudgetIsTheFactorTimesInitialEnergyAndWorkPlusAFloor) {
  ddem::EnergyMonitor monitor;
  monitor.energy_initial = 1.0;  // J
  monitor.energy_input = 0.5;    // J
  ddem::InstabilitySpec spec;
  spec.energy_factor = 4.0;
  const double rho = 1e-3;  // m
  const double floor = 0.5 * 1e8 * (1e-4 * rho) * (1e-4 * rho);
  EXPECT_DOUBLE_EQ(monitor.bound(material(), spec, rho), 4.0 * 1.5 + floor);
  ddem::StepFlags inside, outside;
  inside.energy = 5.9;
  outside.energy = 6.1;
  EXPECT_TRUE(monitor.accept(inside, material(), spec, rho));
  EXPECT_FALSE(monitor.accept(outside, material(), spec, rho));
  EXPECT_TRUE(monitor.energy_runaway());
}

// `.inf` switches the check off, also at rest with a zero budget (inf * 0 is NaN, which the
// check counted as runaway at step 0 until 2026-12-15).
TEST(EnergyMonitor, AnInfiniteFactorSwitchesTheEnergyCheckOffEvenAtRest) {
  ddem::EnergyMonitor monitor;
  ddem::InstabilitySpec spec;
  spec.energy_factor = std::numeric_limits<double>::infinity();
  EXPECT_TRUE(std::isinf(monitor.bound(material(), spec, 1e-3)));
  ddem::StepFlags at_rest, huge;
  huge.energy = 1e300;
  EXPECT_TRUE(monitor.accept(at_rest, material(), spec, 1e-3));
  EXPECT_TRUE(monitor.accept(huge, material(), spec, 1e-3));
  EXPECT_FALSE(monitor.energy_runaway());
  // NaN energy still stops the run.
  ddem::StepFlags nan;
  nan.energy = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(monitor.accept(nan, material(), spec, 1e-3));
}

}  // namespace
