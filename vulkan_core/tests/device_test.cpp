#include <gtest/gtest.h>

#include <algorithm>
#include <cctype>
#include <limits>
#include <string>
#include <vector>

#include "common/error.h"
#include "device/commands.h"
#include "device/context.h"
#include "device/info.h"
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

std::string error_of(const std::vector<VkPhysicalDevice>& devices, const std::string& selector,
                     const std::string& type) {
  try {
    select_device(devices, selector, type);
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

TEST(Device, SelectsByUuidInEitherSpellingAndRefusesOtherTypes) {
  VkDebugUtilsMessengerEXT messenger = VK_NULL_HANDLE;
  VkInstance instance = create_instance(false, &messenger);
  const auto devices = enumerate_devices(instance);
  const std::uint32_t last = static_cast<std::uint32_t>(devices.size() - 1);
  const DeviceIdentity identity = device_identity(devices[last]);
  ASSERT_EQ(identity.uuid.size(), 36u);
  std::string nvidia_smi = "GPU-" + identity.uuid;  // nvidia-smi's spelling, upper case
  std::transform(nvidia_smi.begin() + 4, nvidia_smi.end(), nvidia_smi.begin() + 4,
                 [](unsigned char c) { return static_cast<char>(std::toupper(c)); });
  std::string undashed = identity.uuid;
  undashed.erase(std::remove(undashed.begin(), undashed.end(), '-'), undashed.end());
  for (const std::string& selector : {identity.uuid, nvidia_smi, undashed})
    EXPECT_EQ(select_device(devices, selector), last) << selector;
  // The device's own type selects it; a UUID no device has, and a type no device has, are
  // refused with the list of the devices present (no fallback to another device).
  const std::string own_type = identity.type == "cpu" ? "cpu" : identity.type.substr(0, identity.type.find('_'));
  EXPECT_EQ(select_device(devices, identity.uuid, own_type), last);
  const std::string unknown = error_of(devices, "00000000-0000-0000-0000-000000000000", "");
  EXPECT_NE(unknown.find("no device has that UUID (present: [0] "), std::string::npos) << unknown;
  EXPECT_NE(unknown.find(identity.uuid), std::string::npos) << unknown;
  std::string absent;
  for (const char* type : kDeviceTypes) {
    const std::string name = type == std::string("cpu") ? "cpu" : std::string(type) + "_gpu";
    bool present = false;
    for (const auto& device : devices) present = present || device_identity(device).type == name;
    if (!present) absent = type;
  }
  ASSERT_FALSE(absent.empty()) << "every device type is present: nothing to refuse";
  const std::string refused = error_of(devices, "", absent);
  EXPECT_NE(refused.find("--device-type " + absent + ": no device of that type (present: "), std::string::npos)
      << refused;
  const std::string mismatched = error_of(devices, std::to_string(last), absent);
  EXPECT_NE(mismatched.find("not the " + absent + " device asked for"), std::string::npos) << mismatched;
  EXPECT_NE(error_of(devices, "", "gpu").find("not a device type"), std::string::npos);
  vkDestroyInstance(instance, nullptr);
}

}  // namespace
}  // namespace wbvh
