#include "device/context.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <limits>
#include <sstream>

#include "common/error.h"
#include "device/info.h"
#include "device/vk_check.h"

namespace wbvh {
namespace {

std::uint32_t g_validation_messages = 0;

VKAPI_ATTR VkBool32 VKAPI_CALL on_validation_message(
    VkDebugUtilsMessageSeverityFlagBitsEXT severity, VkDebugUtilsMessageTypeFlagsEXT,
    const VkDebugUtilsMessengerCallbackDataEXT* data, void*) {
  if (severity >= VK_DEBUG_UTILS_MESSAGE_SEVERITY_WARNING_BIT_EXT) {
    ++g_validation_messages;
    std::fprintf(stderr, "wbvh: validation: %s\n", data->pMessage);
  }
  return VK_FALSE;
}

bool has_instance_layer(const char* name) {
  std::uint32_t count = 0;
  vkEnumerateInstanceLayerProperties(&count, nullptr);
  std::vector<VkLayerProperties> layers(count);
  vkEnumerateInstanceLayerProperties(&count, layers.data());
  return std::any_of(layers.begin(), layers.end(),
                     [&](const VkLayerProperties& l) { return std::strcmp(l.layerName, name) == 0; });
}

int type_rank(VkPhysicalDeviceType type) {
  switch (type) {
    case VK_PHYSICAL_DEVICE_TYPE_DISCRETE_GPU: return 0;
    case VK_PHYSICAL_DEVICE_TYPE_INTEGRATED_GPU: return 1;
    case VK_PHYSICAL_DEVICE_TYPE_VIRTUAL_GPU: return 2;
    case VK_PHYSICAL_DEVICE_TYPE_CPU: return 3;
    default: return 4;
  }
}

}  // namespace

std::uint32_t validation_message_count() { return g_validation_messages; }

VkInstance create_instance(bool validate, VkDebugUtilsMessengerEXT* messenger) {
  VkApplicationInfo app{VK_STRUCTURE_TYPE_APPLICATION_INFO};
  app.pApplicationName = "wbvh";
  app.apiVersion = VK_API_VERSION_1_3;
  std::vector<const char*> layers, extensions;
  if (validate) {
    if (!has_instance_layer("VK_LAYER_KHRONOS_validation"))
      throw Error("--validate: VK_LAYER_KHRONOS_validation is not installed (apt package vulkan-validationlayers)");
    layers.push_back("VK_LAYER_KHRONOS_validation");
    extensions.push_back(VK_EXT_DEBUG_UTILS_EXTENSION_NAME);
  }
  VkInstanceCreateInfo info{VK_STRUCTURE_TYPE_INSTANCE_CREATE_INFO};
  info.pApplicationInfo = &app;
  info.enabledLayerCount = static_cast<std::uint32_t>(layers.size());
  info.ppEnabledLayerNames = layers.data();
  info.enabledExtensionCount = static_cast<std::uint32_t>(extensions.size());
  info.ppEnabledExtensionNames = extensions.data();
  VkInstance instance = VK_NULL_HANDLE;
  const VkResult result = vkCreateInstance(&info, nullptr, &instance);
  if (result == VK_ERROR_INCOMPATIBLE_DRIVER)
    throw Error("no Vulkan 1.3 driver found (install mesa-vulkan-drivers: `make setup`)");
  vk_check(result, "creating the Vulkan instance");
  if (validate) {
    VkDebugUtilsMessengerCreateInfoEXT m{VK_STRUCTURE_TYPE_DEBUG_UTILS_MESSENGER_CREATE_INFO_EXT};
    m.messageSeverity = VK_DEBUG_UTILS_MESSAGE_SEVERITY_WARNING_BIT_EXT | VK_DEBUG_UTILS_MESSAGE_SEVERITY_ERROR_BIT_EXT;
    m.messageType = VK_DEBUG_UTILS_MESSAGE_TYPE_GENERAL_BIT_EXT | VK_DEBUG_UTILS_MESSAGE_TYPE_VALIDATION_BIT_EXT |
                    VK_DEBUG_UTILS_MESSAGE_TYPE_PERFORMANCE_BIT_EXT;
    m.pfnUserCallback = on_validation_message;
    auto create = reinterpret_cast<PFN_vkCreateDebugUtilsMessengerEXT>(
        vkGetInstanceProcAddr(instance, "vkCreateDebugUtilsMessengerEXT"));
    vk_check(create(instance, &m, nullptr, messenger), "creating the validation messenger");
  }
  return instance;
}

std::vector<VkPhysicalDevice> enumerate_devices(VkInstance instance) {
  std::uint32_t count = 0;
  vk_check(vkEnumeratePhysicalDevices(instance, &count, nullptr), "listing Vulkan devices");
  std::vector<VkPhysicalDevice> devices(count);
  vk_check(vkEnumeratePhysicalDevices(instance, &count, devices.data()), "listing Vulkan devices");
  if (devices.empty()) throw Error("no Vulkan device found (install mesa-vulkan-drivers: `make setup`)");
  return devices;
}

namespace {

std::string g_pinned_device_type;  // pin_device_type()

// `wbvh info`'s name of a requested type (--device-type), or empty for an unknown one.
std::string type_of_request(const std::string& requested) {
  for (const char* type : kDeviceTypes)
    if (requested == type) return requested == std::string("cpu") ? requested : requested + "_gpu";
  return "";
}

bool is_hex(char c) { return (c >= '0' && c <= '9') || (c >= 'a' && c <= 'f') || (c >= 'A' && c <= 'F'); }

// A deviceUUID as `wbvh info` prints it (lowercase 8-4-4-4-12), from a selector that is
// one: 32 hex digits, with or without the dashes and nvidia-smi's "GPU-" prefix; else empty.
std::string uuid_of_selector(const std::string& selector) {
  std::string text = selector.rfind("GPU-", 0) == 0 ? selector.substr(4) : selector;
  std::string digits;
  for (char c : text) {
    if (c == '-') continue;
    if (!is_hex(c)) return "";
    digits += static_cast<char>(c >= 'A' && c <= 'F' ? c - 'A' + 'a' : c);
  }
  if (digits.size() != 2 * VK_UUID_SIZE) return "";
  return digits.substr(0, 8) + "-" + digits.substr(8, 4) + "-" + digits.substr(12, 4) + "-" + digits.substr(16, 4) +
         "-" + digits.substr(20);
}

}  // namespace

void pin_device_type(std::string type) { g_pinned_device_type = std::move(type); }

std::string device_list_text(const std::vector<VkPhysicalDevice>& devices) {
  std::string text;
  for (std::uint32_t i = 0; i < devices.size(); ++i) {
    const DeviceIdentity d = device_identity(devices[i]);
    text += (i ? "; " : "") + std::string("[") + std::to_string(i) + "] " + d.name + " (" + d.type + ", uuid " +
            d.uuid + (d.pci_bus.empty() ? "" : ", pci " + d.pci_bus) + ")";
  }
  return text.empty() ? "none" : text;
}

std::uint32_t select_device(const std::vector<VkPhysicalDevice>& devices, const std::string& selector,
                            const std::string& requested_type) {
  const std::string requested = requested_type.empty() && selector.empty() ? g_pinned_device_type : requested_type;
  const std::string type = type_of_request(requested);
  if (!requested.empty() && type.empty())
    throw Error("--device-type '" + requested + "': not a device type (discrete, integrated, virtual or cpu)");
  std::vector<VkPhysicalDeviceProperties> props(devices.size());
  std::vector<DeviceIdentity> identities;
  for (std::size_t i = 0; i < devices.size(); ++i) {
    vkGetPhysicalDeviceProperties(devices[i], &props[i]);
    identities.push_back(device_identity(devices[i]));
  }
  const std::string present = " (present: " + device_list_text(devices) + ")";
  auto allowed = [&](std::uint32_t i) { return type.empty() || identities[i].type == type; };
  auto checked = [&](std::uint32_t i) {
    if (!allowed(i))
      throw Error("--device " + selector + " selects " + identities[i].name + ", a " + identities[i].type +
                  " device, not the " + requested + " device asked for by --device-type" + present);
    return i;
  };
  if (selector.empty()) {
    std::int64_t best = -1;
    for (std::uint32_t i = 0; i < devices.size(); ++i)
      if (allowed(i) && (best < 0 || type_rank(props[i].deviceType) < type_rank(props[best].deviceType))) best = i;
    if (best < 0) throw Error("--device-type " + requested + ": no device of that type" + present);
    return static_cast<std::uint32_t>(best);
  }
  if (std::all_of(selector.begin(), selector.end(), [](char c) { return c >= '0' && c <= '9'; })) {
    const unsigned long index = std::stoul(selector);
    if (index >= devices.size())
      throw Error("--device " + selector + ": only " + std::to_string(devices.size()) + " device(s)" + present);
    return checked(static_cast<std::uint32_t>(index));
  }
  if (const std::string uuid = uuid_of_selector(selector); !uuid.empty()) {
    for (std::uint32_t i = 0; i < devices.size(); ++i)
      if (identities[i].uuid == uuid) return checked(i);
    throw Error("--device " + selector + ": no device has that UUID" + present);
  }
  for (std::uint32_t i = 0; i < devices.size(); ++i)
    if (std::strstr(props[i].deviceName, selector.c_str())) return checked(i);
  throw Error("--device '" + selector + "': no device name contains it" + present);
}

bool has_device_extension(VkPhysicalDevice device, const char* name) {
  std::uint32_t count = 0;
  vkEnumerateDeviceExtensionProperties(device, nullptr, &count, nullptr);
  std::vector<VkExtensionProperties> exts(count);
  vkEnumerateDeviceExtensionProperties(device, nullptr, &count, exts.data());
  return std::any_of(exts.begin(), exts.end(),
                     [&](const VkExtensionProperties& e) { return std::strcmp(e.extensionName, name) == 0; });
}

std::string missing_for_ray_query(VkPhysicalDevice device) {
  for (const char* extension : {VK_KHR_ACCELERATION_STRUCTURE_EXTENSION_NAME, VK_KHR_RAY_QUERY_EXTENSION_NAME,
                                VK_KHR_DEFERRED_HOST_OPERATIONS_EXTENSION_NAME})
    if (!has_device_extension(device, extension)) return extension;
  VkPhysicalDeviceRayQueryFeaturesKHR query{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_RAY_QUERY_FEATURES_KHR};
  VkPhysicalDeviceAccelerationStructureFeaturesKHR structure{
      VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_ACCELERATION_STRUCTURE_FEATURES_KHR, &query};
  VkPhysicalDeviceVulkan12Features v12{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_VULKAN_1_2_FEATURES, &structure};
  VkPhysicalDeviceFeatures2 features{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_FEATURES_2, &v12};
  vkGetPhysicalDeviceFeatures2(device, &features);
  if (!structure.accelerationStructure) return "accelerationStructure (VK_KHR_acceleration_structure)";
  if (!query.rayQuery) return "rayQuery (VK_KHR_ray_query)";
  if (!v12.bufferDeviceAddress) return "bufferDeviceAddress";
  return "";
}

Context::Context(const ContextConfig& config) : timeout_s_(config.timeout_s) {
  if (!(timeout_s_ > 0 && timeout_s_ <= kMaxTimeoutS)) {  // also refuses NaN
    std::ostringstream message;
    message << "fence timeout (--timeout-s) " << timeout_s_ << " s: must be in (0, " << kMaxTimeoutS << "] seconds";
    throw Error(message.str());
  }
  instance_ = create_instance(config.validate, &messenger_);
  const auto devices = enumerate_devices(instance_);
  device_index_ = select_device(devices, config.device, config.device_type);
  physical_device_ = devices[device_index_];
  vkGetPhysicalDeviceProperties(physical_device_, &properties_);
  vkGetPhysicalDeviceMemoryProperties(physical_device_, &memory_properties_);
  if (properties_.apiVersion < VK_API_VERSION_1_2)
    throw Error(std::string(properties_.deviceName) + ": Vulkan 1.2 or newer is required", ExitCode::kUnsupported);
  if (!has_device_extension(physical_device_, VK_KHR_PUSH_DESCRIPTOR_EXTENSION_NAME))
    throw Error(std::string(properties_.deviceName) + ": VK_KHR_push_descriptor is required", ExitCode::kUnsupported);

  // Queue family with compute; prefer one without graphics (async compute).
  std::uint32_t family_count = 0;
  vkGetPhysicalDeviceQueueFamilyProperties(physical_device_, &family_count, nullptr);
  std::vector<VkQueueFamilyProperties> families(family_count);
  vkGetPhysicalDeviceQueueFamilyProperties(physical_device_, &family_count, families.data());
  int chosen = -1;
  for (std::uint32_t i = 0; i < family_count; ++i) {
    if (!(families[i].queueFlags & VK_QUEUE_COMPUTE_BIT) || families[i].timestampValidBits == 0) continue;
    if (chosen < 0 || !(families[i].queueFlags & VK_QUEUE_GRAPHICS_BIT)) chosen = static_cast<int>(i);
  }
  if (chosen < 0)
    throw Error(std::string(properties_.deviceName) + ": no compute queue with timestamps", ExitCode::kUnsupported);
  queue_family_ = static_cast<std::uint32_t>(chosen);

  // Capabilities: query, then enable what is present.
  VkPhysicalDeviceSubgroupProperties subgroup{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_SUBGROUP_PROPERTIES};
  VkPhysicalDeviceSubgroupSizeControlProperties size_control{
      VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_SUBGROUP_SIZE_CONTROL_PROPERTIES};
  subgroup.pNext = &size_control;
  VkPhysicalDeviceProperties2 props2{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_PROPERTIES_2, &subgroup};
  vkGetPhysicalDeviceProperties2(physical_device_, &props2);

  VkPhysicalDeviceShaderClockFeaturesKHR clock{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_SHADER_CLOCK_FEATURES_KHR};
  VkPhysicalDevicePipelineExecutablePropertiesFeaturesKHR executable{
      VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_PIPELINE_EXECUTABLE_PROPERTIES_FEATURES_KHR};
  VkPhysicalDeviceVulkan13Features v13{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_VULKAN_1_3_FEATURES};
  VkPhysicalDeviceVulkan12Features v12{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_VULKAN_1_2_FEATURES};
  const bool has_clock = has_device_extension(physical_device_, VK_KHR_SHADER_CLOCK_EXTENSION_NAME);
  const bool has_executable =
      has_device_extension(physical_device_, VK_KHR_PIPELINE_EXECUTABLE_PROPERTIES_EXTENSION_NAME);
  const bool api13 = properties_.apiVersion >= VK_API_VERSION_1_3;
  void* chain = nullptr;
  auto link = [&chain](auto& s) { s.pNext = chain; chain = &s; };
  link(v12);
  if (api13) link(v13);
  if (has_clock) link(clock);
  if (has_executable) link(executable);
  VkPhysicalDeviceFeatures2 features{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_FEATURES_2, chain};
  vkGetPhysicalDeviceFeatures2(physical_device_, &features);

  capabilities_.subgroup_size = subgroup.subgroupSize;
  capabilities_.subgroup_size_control = api13 && v13.subgroupSizeControl;
  capabilities_.min_subgroup_size = size_control.minSubgroupSize;
  capabilities_.max_subgroup_size = size_control.maxSubgroupSize;
  capabilities_.shader_subgroup_clock = has_clock && clock.shaderSubgroupClock;
  capabilities_.shader_device_clock = has_clock && clock.shaderDeviceClock;
  capabilities_.pipeline_executable_properties = has_executable && executable.pipelineExecutableInfo;
  if (config.ray_query) {
    const std::string missing = missing_for_ray_query(physical_device_);
    if (!missing.empty())
      throw Error(std::string(properties_.deviceName) + ": --backend ray_query needs " + missing +
                      ", which the device lacks",
                  ExitCode::kUnsupported);
    capabilities_.ray_query = true;
  }
  capabilities_.shader_int64 = features.features.shaderInt64;
  capabilities_.shader_float64 = features.features.shaderFloat64;
  capabilities_.buffer_device_address = v12.bufferDeviceAddress;
  capabilities_.timestamp_period_ns = properties_.limits.timestampPeriod;
  capabilities_.timestamp_valid_bits = families[queue_family_].timestampValidBits;

  // Enable only what the kernels use.
  VkPhysicalDeviceFeatures2 enabled{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_FEATURES_2};
  enabled.features.shaderInt64 = features.features.shaderInt64;
  enabled.features.shaderFloat64 = features.features.shaderFloat64;
  VkPhysicalDeviceVulkan12Features en12{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_VULKAN_1_2_FEATURES};
  en12.storageBuffer8BitAccess = v12.storageBuffer8BitAccess;
  en12.shaderFloat16 = VK_FALSE;
  en12.hostQueryReset = v12.hostQueryReset;
  en12.bufferDeviceAddress = v12.bufferDeviceAddress;
  VkPhysicalDeviceVulkan13Features en13{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_VULKAN_1_3_FEATURES};
  en13.subgroupSizeControl = capabilities_.subgroup_size_control;
  en13.computeFullSubgroups = api13 && v13.computeFullSubgroups;
  VkPhysicalDeviceShaderClockFeaturesKHR en_clock{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_SHADER_CLOCK_FEATURES_KHR};
  en_clock.shaderSubgroupClock = capabilities_.shader_subgroup_clock;
  en_clock.shaderDeviceClock = capabilities_.shader_device_clock;
  VkPhysicalDevicePipelineExecutablePropertiesFeaturesKHR en_exec{
      VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_PIPELINE_EXECUTABLE_PROPERTIES_FEATURES_KHR};
  en_exec.pipelineExecutableInfo = capabilities_.pipeline_executable_properties;
  std::vector<const char*> extensions{VK_KHR_PUSH_DESCRIPTOR_EXTENSION_NAME};
  chain = nullptr;
  link(en12);
  if (api13) link(en13);
  if (has_clock) {
    link(en_clock);
    extensions.push_back(VK_KHR_SHADER_CLOCK_EXTENSION_NAME);
  }
  if (capabilities_.pipeline_executable_properties) {
    link(en_exec);
    extensions.push_back(VK_KHR_PIPELINE_EXECUTABLE_PROPERTIES_EXTENSION_NAME);
  }
  VkPhysicalDeviceAccelerationStructureFeaturesKHR en_structure{
      VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_ACCELERATION_STRUCTURE_FEATURES_KHR};
  en_structure.accelerationStructure = VK_TRUE;
  VkPhysicalDeviceRayQueryFeaturesKHR en_query{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_RAY_QUERY_FEATURES_KHR};
  en_query.rayQuery = VK_TRUE;
  if (capabilities_.ray_query) {
    link(en_structure);
    link(en_query);
    extensions.insert(extensions.end(), {VK_KHR_ACCELERATION_STRUCTURE_EXTENSION_NAME, VK_KHR_RAY_QUERY_EXTENSION_NAME,
                                         VK_KHR_DEFERRED_HOST_OPERATIONS_EXTENSION_NAME});
  }
  enabled.pNext = chain;

  const float priority = 1.0f;
  VkDeviceQueueCreateInfo queue_info{VK_STRUCTURE_TYPE_DEVICE_QUEUE_CREATE_INFO};
  queue_info.queueFamilyIndex = queue_family_;
  queue_info.queueCount = 1;
  queue_info.pQueuePriorities = &priority;
  VkDeviceCreateInfo device_info{VK_STRUCTURE_TYPE_DEVICE_CREATE_INFO, &enabled};
  device_info.queueCreateInfoCount = 1;
  device_info.pQueueCreateInfos = &queue_info;
  device_info.enabledExtensionCount = static_cast<std::uint32_t>(extensions.size());
  device_info.ppEnabledExtensionNames = extensions.data();
  vk_check(vkCreateDevice(physical_device_, &device_info, nullptr, &device_),
           std::string("creating the logical device on ") + properties_.deviceName);
  vkGetDeviceQueue(device_, queue_family_, 0, &queue_);
  push_descriptor_set_ =
      reinterpret_cast<PFN_vkCmdPushDescriptorSetKHR>(vkGetDeviceProcAddr(device_, "vkCmdPushDescriptorSetKHR"));

  VkCommandPoolCreateInfo pool_info{VK_STRUCTURE_TYPE_COMMAND_POOL_CREATE_INFO};
  pool_info.flags = VK_COMMAND_POOL_CREATE_RESET_COMMAND_BUFFER_BIT;
  pool_info.queueFamilyIndex = queue_family_;
  vk_check(vkCreateCommandPool(device_, &pool_info, nullptr, &command_pool_), "creating the command pool");
}

Context::~Context() {
  if (device_) {
    vkDeviceWaitIdle(device_);
    if (command_pool_) vkDestroyCommandPool(device_, command_pool_, nullptr);
    vkDestroyDevice(device_, nullptr);
  }
  if (messenger_) {
    auto destroy = reinterpret_cast<PFN_vkDestroyDebugUtilsMessengerEXT>(
        vkGetInstanceProcAddr(instance_, "vkDestroyDebugUtilsMessengerEXT"));
    destroy(instance_, messenger_, nullptr);
  }
  if (instance_) vkDestroyInstance(instance_, nullptr);
}

std::uint32_t Context::find_memory_type(std::uint32_t type_bits, VkMemoryPropertyFlags required,
                                        VkMemoryPropertyFlags preferred) const {
  int fallback = -1;
  for (std::uint32_t i = 0; i < memory_properties_.memoryTypeCount; ++i) {
    if (!(type_bits & (1u << i))) continue;
    const VkMemoryPropertyFlags flags = memory_properties_.memoryTypes[i].propertyFlags;
    if ((flags & required) != required) continue;
    if ((flags & preferred) == preferred) return i;
    if (fallback < 0) fallback = static_cast<int>(i);
  }
  if (fallback < 0) throw Error("no Vulkan memory type with the required properties", ExitCode::kOutOfMemory);
  return static_cast<std::uint32_t>(fallback);
}

std::uint64_t fence_timeout_ns(double seconds) {
  constexpr auto kForever = std::numeric_limits<std::uint64_t>::max();
  const double ns = seconds * 1e9;
  if (!(ns < 0x1p64)) return kForever;  // also NaN
  return ns > 0 ? static_cast<std::uint64_t>(ns) : 0;
}

void Context::wait(VkFence fence, const std::string& label) const {
  ++activity_.fence_waits;
  const auto start = std::chrono::steady_clock::now();
  const VkResult result = vkWaitForFences(device_, 1, &fence, VK_TRUE, fence_timeout_ns(timeout_s_));
  if (result == VK_TIMEOUT) {
    const double waited = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    exit_hung_dispatch(label, waited);
  }
  vk_check(result, "waiting for " + label);
}

}  // namespace wbvh
