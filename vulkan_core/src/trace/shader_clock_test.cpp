#include "trace/shader_clock.h"

#include <gtest/gtest.h>

namespace wbvh {
namespace {

TEST(ShaderClock, PeriodPerVendor) {
  EXPECT_DOUBLE_EQ(shader_clock_period(0x10DE).tick_ns, 1.0);   // NVIDIA
  EXPECT_DOUBLE_EQ(shader_clock_period(0x1002).tick_ns, 10.0);  // AMD, 100 MHz
  EXPECT_DOUBLE_EQ(shader_clock_period(0x10005).tick_ns, 1.0);  // Mesa (lavapipe)
  EXPECT_NE(shader_clock_period(0x8086).source.find("assumed"), std::string::npos);
}

// A clock read with the right period agrees within the band; the same
// readings taken at a wrong period (100 MHz read as ns, a 2 GHz counter read
// as ns) are marked.
TEST(ShaderClock, WrongPeriodFallsOutsideTheBand) {
  auto check = [](double tick_ns, double ticks_per_ms, bool separated) {
    ClockCheck c;
    c.period = {tick_ns, "test"};
    c.separated = separated;
    // 90% of long dispatches, 20% of a short one that start and stop dominate.
    for (double ms : {2.0, 30.0, 5.0}) c.record(ticks_per_ms * ms * 0.9, ms);
    c.record(ticks_per_ms * 0.1 * 0.2, 0.1);
    return c;
  };
  const ClockCheck right = check(1.0, 1e6, true);
  EXPECT_NEAR(right.ratio(), (0.9 * 37 + 0.02) / 37.1, 1e-9);
  EXPECT_NEAR(right.best_ratio, 0.9, 1e-9);
  EXPECT_TRUE(right.ok());
  // Only short dispatches, all below the band: marked, since nothing confirms the period.
  ClockCheck short_only;
  short_only.record(0.1e6 * 0.2, 0.1);
  EXPECT_FALSE(short_only.ok());
  EXPECT_FALSE(check(1.0, 1e5, true).ok());  // AMD's 100 MHz taken for ns: 0.09
  EXPECT_TRUE(check(10.0, 1e5, true).ok());
  EXPECT_FALSE(check(1.0, 2e6, true).ok());  // a 2 GHz counter taken for ns: 1.8
  EXPECT_FALSE(check(1.0, 2e6, false).ok());
  EXPECT_TRUE(check(1.0, 1e5, false).ok());  // single kernel: the upper bound alone
  const nlohmann::ordered_json j = to_json(check(1.0, 1e5, true));
  EXPECT_EQ(j["ok"], false);
  EXPECT_NEAR(j["calibrated_tick_ns"].get<double>(), 37.1 / (0.09 * 37 + 0.002), 1e-6);
  EXPECT_NEAR(j["best_ratio"].get<double>(), 0.09, 1e-9);
  EXPECT_EQ(j["band"][0], ClockCheck::kLower);
  EXPECT_FALSE(ClockCheck{}.ok());  // nothing compared is not a confirmation
}

}  // namespace
}  // namespace wbvh
