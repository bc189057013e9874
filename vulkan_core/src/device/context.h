#pragma once
#include <vulkan/vulkan.h>

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace wbvh {

// The longest fence wait accepted (about 11.6 days): far beyond any real
// dispatch, and far inside the uint64_t nanoseconds vkWaitForFences takes.
inline constexpr double kMaxTimeoutS = 1e6;

// What the instance is created with and how a physical device is chosen.
struct ContextConfig {
  bool validate = false;      // Khronos validation layer; messages are counted
  std::string device;         // index, deviceUUID or name substring; empty = best present
  double timeout_s = 120.0;   // every fence wait, in (0, kMaxTimeoutS]
  // Enable the driver's ray tracing (--backend ray_query); a device without
  // it is refused (ExitCode::kUnsupported). Off, runs enable exactly what
  // they did before it existed.
  bool ray_query = false;
  // discrete, integrated, virtual or cpu: only a device of this type is taken (empty: any).
  std::string device_type;
};

// The device types --device-type and ContextConfig::device_type take.
inline constexpr const char* kDeviceTypes[] = {"discrete", "integrated", "virtual", "cpu"};

// Optional capabilities found on the chosen device (and enabled when present).
struct DeviceCapabilities {
  std::uint32_t subgroup_size = 0;
  bool subgroup_size_control = false;
  std::uint32_t min_subgroup_size = 0, max_subgroup_size = 0;
  bool shader_subgroup_clock = false;
  bool shader_device_clock = false;
  bool pipeline_executable_properties = false;
  bool ray_query = false;  // enabled: ContextConfig::ray_query on a device that has it
  bool shader_int64 = false;
  bool shader_float64 = false;  // the device CWBVH encoder's doubles (bvh/cwbvh_encode.h)
  bool buffer_device_address = false;  // storage buffers also get a device address (Buffer::address)
  float timestamp_period_ns = 1.0f;
  std::uint32_t timestamp_valid_bits = 0;
};

// What the host asked of the device, counted since the context was made:
// dispatches recorded, fence waits (every host wait for the device, staged
// transfers' included) and buffer reads by the host. A build reports the
// difference over its stages (bvh/device_build.cpp).
struct DeviceActivity {
  std::uint64_t dispatches = 0, fence_waits = 0, readbacks = 0;
};

// Instance, the chosen physical device, one compute queue and a command pool.
class Context {
 public:
  explicit Context(const ContextConfig& config);
  ~Context();
  Context(const Context&) = delete;
  Context& operator=(const Context&) = delete;

  VkInstance instance() const { return instance_; }
  VkPhysicalDevice physical_device() const { return physical_device_; }
  VkDevice device() const { return device_; }
  VkQueue queue() const { return queue_; }
  std::uint32_t queue_family() const { return queue_family_; }
  VkCommandPool command_pool() const { return command_pool_; }
  const VkPhysicalDeviceProperties& properties() const { return properties_; }
  const DeviceCapabilities& capabilities() const { return capabilities_; }
  std::uint32_t device_index() const { return device_index_; }
  double timeout_s() const { return timeout_s_; }
  PFN_vkCmdPushDescriptorSetKHR push_descriptor_set() const { return push_descriptor_set_; }

  // Finds a memory type with all `required` flags, preferring `preferred`.
  std::uint32_t find_memory_type(std::uint32_t type_bits, VkMemoryPropertyFlags required,
                                 VkMemoryPropertyFlags preferred) const;

  // Waits for `fence` at most timeout_s(); a timeout ends the process with
  // ExitCode::kFenceTimeout naming `label` (see exit_hung_dispatch).
  void wait(VkFence fence, const std::string& label) const;

  DeviceActivity& activity() const { return activity_; }

 private:
  mutable DeviceActivity activity_;
  VkInstance instance_ = VK_NULL_HANDLE;
  VkDebugUtilsMessengerEXT messenger_ = VK_NULL_HANDLE;
  VkPhysicalDevice physical_device_ = VK_NULL_HANDLE;
  VkDevice device_ = VK_NULL_HANDLE;
  VkQueue queue_ = VK_NULL_HANDLE;
  std::uint32_t queue_family_ = 0;
  std::uint32_t device_index_ = 0;
  VkCommandPool command_pool_ = VK_NULL_HANDLE;
  VkPhysicalDeviceProperties properties_{};
  VkPhysicalDeviceMemoryProperties memory_properties_{};
  DeviceCapabilities capabilities_{};
  double timeout_s_ = 120.0;
  PFN_vkCmdPushDescriptorSetKHR push_descriptor_set_ = nullptr;
};

// Instance without a device, for listing devices (`wbvh info`).
VkInstance create_instance(bool validate, VkDebugUtilsMessengerEXT* messenger);
std::vector<VkPhysicalDevice> enumerate_devices(VkInstance instance);
// Index of the device `selector` names (index, deviceUUID with or without nvidia-smi's
// "GPU-" prefix, or name substring), or the best one present when it is empty: discrete,
// then integrated, virtual, CPU; `type` (kDeviceTypes, empty: any) restricts both. No
// fallback: where nothing matches, an Error lists the devices present.
std::uint32_t select_device(const std::vector<VkPhysicalDevice>& devices, const std::string& selector,
                            const std::string& type = "");
// "[0] NAME (TYPE, uuid UUID, pci BUS); [1] ...", for messages.
std::string device_list_text(const std::vector<VkPhysicalDevice>& devices);
// The type a selection that names neither device nor type asks for (initially none: the
// best present). The core's tests pin "cpu" (vulkan_core/tests/test_main.cpp): their exact
// counters, images and Embree agreement assume the CPU driver whatever the default device.
void pin_device_type(std::string type);
bool has_device_extension(VkPhysicalDevice device, const char* name);
// What --backend ray_query needs that `device` lacks (the first missing
// extension or feature, by its Vulkan name), or empty when it has it all:
// VK_KHR_acceleration_structure, VK_KHR_ray_query, VK_KHR_deferred_host_operations
// (which the first requires) and bufferDeviceAddress.
std::string missing_for_ray_query(VkPhysicalDevice device);

// `seconds` as vkWaitForFences' nanoseconds, saturating at UINT64_MAX (wait
// forever) where the product would not fit: a cast would wrap it to ~0 s.
std::uint64_t fence_timeout_ns(double seconds);

// Validation-layer messages (warnings and errors) seen so far in this process.
std::uint32_t validation_message_count();

}  // namespace wbvh
