#include "measure/interference.h"

#include <gtest/gtest.h>

namespace wbvh {
namespace {

TEST(Interference, StealIsTheEighthFieldOfTheAggregateCpuLine) {
  const char* stat =
      "cpu  4705 356 584 3699176 23060 0 277 4321 0 0\n"
      "cpu0 1393280 32966 572056 13343292 6130 0 17875 99 0 0\n";
  EXPECT_EQ(parse_steal_jiffies(stat), 4321u);
  EXPECT_EQ(parse_steal_jiffies("cpu0 1 2 3 4 5 6 7 8\n"), std::nullopt);  // no aggregate line
  EXPECT_EQ(parse_steal_jiffies("cpu  1 2 3 4 5 6 7\n"), std::nullopt);    // no steal field
}

TEST(Interference, ASampleIsTheDifferenceOfTwoReadingsAndItsShareIsOverAllCpus) {
  const Interference sample = between({100, 40, 1000}, {300, 190, 1100});
  EXPECT_DOUBLE_EQ(sample.wall_ms, 200);
  EXPECT_DOUBLE_EQ(sample.process_cpu_ms, 150);
  EXPECT_DOUBLE_EQ(*sample.steal_ms, 100);
  const auto json = interference_json({sample, between({0, 0, std::nullopt}, {10, 5, 3})});
  const double cpus = json["cpus"].get<double>();
  EXPECT_DOUBLE_EQ(json["steal_share"][0].get<double>(), 100 / (200 * cpus));
  EXPECT_TRUE(json["steal_ms"][1].is_null());  // unknown at either end: unknown
}

TEST(Interference, ReadingsAdvance) {
  const InterferenceReading a = read_interference();
  volatile double sink = 0;
  for (int i = 0; i < 2000000; ++i) sink = sink + i;
  const InterferenceReading b = read_interference();
  EXPECT_GT(b.wall_ms, a.wall_ms);
  EXPECT_GT(b.process_cpu_ms, a.process_cpu_ms);
}

}  // namespace
}  // namespace wbvh
