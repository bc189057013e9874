#include "trace/dispatch_size.h"

#include <gtest/gtest.h>

#include <cstdlib>

namespace wbvh {
namespace {

TEST(DispatchSize, CpuDeviceGetsAtMostOneWorkgroupPerDriverThread) {
  Context context({false, "", 30.0});
  if (context.properties().deviceType != VK_PHYSICAL_DEVICE_TYPE_CPU) GTEST_SKIP() << "not a CPU device";
  const char* saved = std::getenv("LP_NUM_THREADS");
  const std::string previous = saved ? saved : "";
  setenv("LP_NUM_THREADS", "3", 1);
  EXPECT_EQ(concurrent_cpu_workgroups(), 3u);
  EXPECT_EQ(resident_workgroups(context, 0).workgroups, 3u);
  EXPECT_EQ(resident_workgroups(context, 2).workgroups, 2u);
  const DispatchSize capped = resident_workgroups(context, 100);
  EXPECT_EQ(capped.workgroups, 3u);
  EXPECT_NE(capped.reason.find("capped"), std::string::npos);
  setenv("LP_NUM_THREADS", "500", 1);
  EXPECT_EQ(concurrent_cpu_workgroups(), 32u);  // llvmpipe's own limit
  if (saved) setenv("LP_NUM_THREADS", previous.c_str(), 1);
  else unsetenv("LP_NUM_THREADS");
  EXPECT_GE(traversal_workgroups(context, 1 << 20, 64).workgroups, 1u);
}

}  // namespace
}  // namespace wbvh
