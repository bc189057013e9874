#include <gtest/gtest.h>

#include <limits>
#include <vector>

#include "common/error.h"
#include "device/commands.h"
#include "device/context.h"
#include "device/pipeline.h"
#include "device/timestamps.h"

namespace wbvh {
namespace {

TEST(Device, DispatchWritesExpectedValuesWithoutValidationMessages) {
  Context context({/*validate=*/true, "", 30.0});
  PipelineCache pipelines(context);
  struct Push { std::uint32_t count, multiplier; } push{1000, 7};
  Buffer values(context, push.count * 4, "values");
  Commands commands(context);
  Timestamps timestamps(context, 2);
  timestamps.reset(commands);
  timestamps.write(commands, 0);
  commands.dispatch(pipelines.get({"test/iota", {32}, 1, sizeof(Push)}), {&values}, push, (push.count + 31) / 32);
  timestamps.write(commands, 1);
  commands.submit_and_wait("iota");
  const auto result = values.download_vector<std::uint32_t>(push.count);
  for (std::uint32_t i = 0; i < push.count; ++i) ASSERT_EQ(result[i], i * 7) << "at " << i;
  const auto ticks = timestamps.read();
  EXPECT_GE(timestamps.elapsed_ms(ticks, 0, 1), 0.0);
  EXPECT_EQ(validation_message_count(), 0u);
}

TEST(Device, FenceTimeoutSaturatesInsteadOfWrapping) {
  EXPECT_EQ(fence_timeout_ns(2.5), 2'500'000'000u);
  EXPECT_EQ(fence_timeout_ns(kMaxTimeoutS), 1'000'000'000'000'000u);
  constexpr auto kForever = std::numeric_limits<std::uint64_t>::max();
  EXPECT_EQ(fence_timeout_ns(2e10), kForever);  // 2e19 ns overflow uint64_t: the plain cast gave 0 s
  EXPECT_EQ(fence_timeout_ns(std::numeric_limits<double>::infinity()), kForever);
}

TEST(Device, ContextRefusesTimeoutsOutsideTheRange) {
  for (const double seconds : {0.0, -1.0, kMaxTimeoutS * 2, std::numeric_limits<double>::quiet_NaN()}) {
    try {
      Context context({false, "", seconds});
      ADD_FAILURE() << "no error for timeout " << seconds;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("must be in (0, 1e+06] seconds"), std::string::npos) << e.what();
    }
  }
}

TEST(Device, PipelinesAreCachedPerDescription) {
  Context context({false, "", 30.0});
  PipelineCache pipelines(context);
  const Pipeline& a = pipelines.get({"test/iota", {32}, 1, 8});
  const Pipeline& b = pipelines.get({"test/iota", {32}, 1, 8});
  const Pipeline& c = pipelines.get({"test/iota", {64}, 1, 8});
  EXPECT_EQ(&a, &b);
  EXPECT_NE(a.pipeline, c.pipeline);
}

TEST(Device, SelectsByIndexAndNameAndRejectsUnknown) {
  VkDebugUtilsMessengerEXT messenger = VK_NULL_HANDLE;
  VkInstance instance = create_instance(false, &messenger);
  const auto devices = enumerate_devices(instance);
  VkPhysicalDeviceProperties props;
  vkGetPhysicalDeviceProperties(devices[0], &props);
  EXPECT_EQ(select_device(devices, "0"), 0u);
  EXPECT_EQ(select_device(devices, std::string(props.deviceName).substr(0, 4)),
            select_device(devices, std::string(props.deviceName)));
  EXPECT_THROW(select_device(devices, "no-such-device-name"), std::exception);
  EXPECT_THROW(select_device(devices, "99"), std::exception);
  vkDestroyInstance(instance, nullptr);
}

}  // namespace
}  // namespace wbvh
