#include <gtest/gtest.h>

#include <vector>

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
