#include "params/trace_config.h"

#include <gtest/gtest.h>

#include "common/error.h"

namespace wbvh {
namespace {

TEST(TraceConfig, ParsesExtents) {
  const Extent2 e = parse_extent("32x2", "--workgroup");
  EXPECT_EQ(e.x, 32u);
  EXPECT_EQ(e.y, 2u);
  EXPECT_EQ(parse_extent("1920x1080", "--resolution").area(), 1920u * 1080u);
  for (const char* bad : {"32", "32x", "x2", "0x4", "4x0", "32x2x1", "-1x2", "a x b", "32X2", ""})
    EXPECT_THROW(parse_extent(bad, "--workgroup"), Error) << bad;
  try {
    parse_extent("7", "--resolution");
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("--resolution 7"), std::string::npos);
  }
}

TEST(TraceConfig, FetchThresholdScalesThePapersTwentyOfThirtyTwo) {
  TraceConfig c;
  EXPECT_EQ(effective_fetch_threshold(c, 32), 20u);
  EXPECT_EQ(effective_fetch_threshold(c, 8), 5u);
  EXPECT_EQ(effective_fetch_threshold(c, 64), 40u);
  EXPECT_EQ(effective_fetch_threshold(c, 1), 1u);
  c.fetch_threshold = 3;
  EXPECT_EQ(effective_fetch_threshold(c, 8), 3u);
  c.fetch_threshold = 9;
  EXPECT_THROW(effective_fetch_threshold(c, 8), Error);
}

TEST(TraceConfig, KernelModesAndLimits) {
  EXPECT_EQ(kernel_mode_from_string("single"), KernelMode::kSingle);
  EXPECT_EQ(to_string(kernel_mode_from_string("separated")), "separated");
  EXPECT_THROW(kernel_mode_from_string("fused"), Error);
  TraceConfig c;
  EXPECT_NO_THROW(validate(c, 4, "gpu"));
  EXPECT_EQ(c.launches(), 15u * 9u);
  c.stack_size = 1025;
  EXPECT_THROW(validate(c, 4, "gpu"), Error);
  c = {};
  c.spp = 0;
  EXPECT_THROW(validate(c, 4, "gpu"), Error);
}

}  // namespace
}  // namespace wbvh
