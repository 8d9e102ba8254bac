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
  EXPECT_TRUE(monitor.accept(outside, material(), spec, rho));  // one step above: not yet
  EXPECT_FALSE(monitor.energy_runaway());
  // Between steps (before a checkpoint) the same state gets the same verdict, and counts as no
  // step of its own.
  EXPECT_TRUE(monitor.accept(outside, material(), spec, rho, false));
  EXPECT_FALSE(monitor.accept(outside, material(), spec, rho));  // the second in a row
  EXPECT_TRUE(monitor.energy_runaway());
  EXPECT_FALSE(monitor.accept(outside, material(), spec, rho, false));
}

// Near its limit the lagged scheme's start-up transient alternates from one step to the next
// (measured on a BCC specimen at 0.98 of the limit: 3.3, 0.6, 3.9, 1.0, 4.04, 1.3 ... times the
// budget, then down to 0.26 by step 80); a divergence stays above the budget. Steps above the
// budget every other step never stop the run; NaN stops it at once.
TEST(EnergyMonitor, AnAlternatingTransientDoesNotStopTheRunButTwoStepsInARowAndNanDo) {
  ddem::EnergyMonitor monitor;
  monitor.energy_initial = 1.0;  // J
  ddem::InstabilitySpec spec;
  spec.energy_factor = 4.0;
  const double rho = 1e-3;
  ddem::StepFlags high, low, nan;
  high.energy = 4.2;
  low.energy = 1.3;
  nan.energy = std::numeric_limits<double>::quiet_NaN();
  for (int k = 0; k < 10; ++k) {
    EXPECT_TRUE(monitor.accept(high, material(), spec, rho)) << k;
    EXPECT_TRUE(monitor.accept(low, material(), spec, rho)) << k;
  }
  EXPECT_TRUE(monitor.accept(high, material(), spec, rho));
  EXPECT_FALSE(monitor.accept(high, material(), spec, rho));
  ddem::EnergyMonitor fresh;
  fresh.energy_initial = 1.0;
  EXPECT_FALSE(fresh.accept(nan, material(), spec, rho));
  EXPECT_TRUE(fresh.energy_runaway());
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
