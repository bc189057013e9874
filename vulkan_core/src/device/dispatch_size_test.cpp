#include "device/dispatch_size.h"

#include <gtest/gtest.h>

#include <cstdlib>

#include "common/error.h"

namespace wbvh {
namespace {

TEST(DispatchSize, CpuDeviceLaunchesSeveralWorkgroupsPerDriverThreadForDiscovery) {
  Context context({false, "", 30.0});
  if (context.properties().deviceType != VK_PHYSICAL_DEVICE_TYPE_CPU) GTEST_SKIP() << "not a CPU device";
  const char* saved = std::getenv("LP_NUM_THREADS");
  const std::string previous = saved ? saved : "";
  setenv("LP_NUM_THREADS", "3", 1);
  EXPECT_EQ(concurrent_cpu_workgroups(), 3u);
  const DispatchSize generous = single_kernel_workgroups(context, 0, 64, 1);
  EXPECT_EQ(generous.workgroups, 12u);
  ASSERT_TRUE(generous.discovery.has_value());
  EXPECT_GT(generous.discovery->window, 0u);
  EXPECT_EQ(generous.discovery->target, 3u);
  EXPECT_EQ(generous.discovery->renders, 0u);
  // A request launches exactly that many, more than the driver threads included.
  const DispatchSize forced = single_kernel_workgroups(context, 100, 64, 1);
  EXPECT_EQ(forced.workgroups, 100u);
  EXPECT_EQ(forced.discovery->target, 100u);
  EXPECT_NE(forced.reason.find("--persistent-workgroups 100"), std::string::npos);
  setenv("LP_NUM_THREADS", "500", 1);
  EXPECT_EQ(concurrent_cpu_workgroups(), 32u);  // llvmpipe's own limit
  if (saved) setenv("LP_NUM_THREADS", previous.c_str(), 1);
  else unsetenv("LP_NUM_THREADS");
  EXPECT_FALSE(traversal_workgroups(device_residency(context), 0, 1 << 20, 64).discovery.has_value());
}

// The separated traversal launches what is resident, whatever the rays: the
// count stops growing with the launch once the device is full.
TEST(DispatchSize, TraversalLaunchDoesNotGrowWithTheRays) {
  Residency cpu{true, 3, 0, 0, 65535};
  Residency gpu{false, 0, 132, 2048, 65535};  // an H100's SMs and resident invocations
  Residency unreported{false, 0, 0, 0, 65535};
  for (std::uint32_t rays : {1920u * 1080u, 3840u * 2160u, 4096u * 4096u}) {
    EXPECT_EQ(traversal_workgroups(cpu, 0, rays, 64).workgroups, 3u) << rays;
    EXPECT_EQ(traversal_workgroups(gpu, 0, rays, 64).workgroups, 132u * 32u) << rays;
    EXPECT_EQ(traversal_workgroups(unreported, 0, rays, 64).workgroups,
              std::min(kUnreportedResidentInvocations / 64, (rays + 63) / 64))
        << rays;
  }
  // Fewer rays than the device holds: no more workgroups than they need.
  EXPECT_EQ(traversal_workgroups(gpu, 0, 1000, 64).workgroups, 16u);
  EXPECT_EQ(traversal_workgroups(cpu, 0, 10, 64).workgroups, 1u);
  EXPECT_EQ(traversal_workgroups(unreported, 0, 64 * 64, 64).workgroups, 64u);
  // A per-unit count rounds up to whole workgroups.
  EXPECT_EQ(traversal_workgroups(gpu, 0, 1u << 24, 1000).workgroups, 132u * 3u);
  // A request launches exactly that many, more than resident included; beyond the dispatch limit it is refused.
  const DispatchSize forced = traversal_workgroups(cpu, 500, 64 * 64, 64);
  EXPECT_EQ(forced.workgroups, 500u);
  EXPECT_NE(forced.reason.find("--persistent-workgroups 500"), std::string::npos);
  EXPECT_THROW(traversal_workgroups(cpu, 70000, 64, 64), Error);
}

TEST(DispatchSize, ParticipationKeepsTheFewestAndMostSubgroupsAndWorkgroups) {
  DispatchSize size{4, "why", std::nullopt, 8, {}, {}};
  for (std::uint32_t subgroups : {32u, 5u, 17u}) size.participating_subgroups.record(subgroups);
  for (std::uint32_t workgroups : {4u, 1u, 3u}) size.participating_workgroups.record(workgroups);
  const nlohmann::ordered_json j = to_json(size);
  EXPECT_EQ(j["launched_subgroups"], 32);
  EXPECT_EQ(j["participating_subgroups"]["min"], 5);
  EXPECT_EQ(j["participating_subgroups"]["max"], 32);
  EXPECT_EQ(j["participating_subgroups"]["launches"], 3);
  EXPECT_EQ(j["participating_workgroups"]["min"], 1);
  EXPECT_EQ(j["participating_workgroups"]["max"], 4);
  EXPECT_EQ(j["participating_workgroups"]["launches"], 3);
  EXPECT_FALSE(to_json(DispatchSize{}).contains("participating_subgroups"));
  EXPECT_FALSE(to_json(DispatchSize{}).contains("participating_workgroups"));
}

TEST(DispatchSize, RequestBeyondTheDispatchLimitIsRefused) {
  Context context({false, "", 30.0});
  const std::uint32_t limit = context.properties().limits.maxComputeWorkGroupCount[0];
  if (limit == UINT32_MAX) GTEST_SKIP() << "the device dispatches any 32-bit count";
  try {
    single_kernel_workgroups(context, limit + 1, 64, 1);
    FAIL() << "expected a refusal";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ExitCode::kUnsupported);
    EXPECT_NE(std::string(e.what()).find(std::to_string(limit)), std::string::npos);
  }
}

TEST(DispatchSize, DiscoveryKeepsTheFewestAndMostAdmitted) {
  OccupancyDiscovery discovery{256, 12};
  for (std::uint32_t admitted : {3u, 1u, 4u}) discovery.record(admitted);
  EXPECT_EQ(discovery.fewest, 1u);
  EXPECT_EQ(discovery.most, 4u);
  EXPECT_EQ(discovery.renders, 3u);
  const nlohmann::ordered_json j = to_json(DispatchSize{12, "why", discovery});
  EXPECT_EQ(j["discovery_window"], 256);
  EXPECT_EQ(j["discovery_target"], 12);
  EXPECT_EQ(j["discovered_workgroups"]["min"], 1);
  EXPECT_EQ(j["discovered_workgroups"]["max"], 4);
  EXPECT_EQ(j["discovered_workgroups"]["renders"], 3);
}

}  // namespace
}  // namespace wbvh
