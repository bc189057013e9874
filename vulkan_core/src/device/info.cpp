#include "device/info.h"

#include <cstdio>
#include <string>
#include <vector>

#include "device/context.h"

namespace wbvh {
namespace {

const char* type_name(VkPhysicalDeviceType type) {
  switch (type) {
    case VK_PHYSICAL_DEVICE_TYPE_DISCRETE_GPU: return "discrete_gpu";
    case VK_PHYSICAL_DEVICE_TYPE_INTEGRATED_GPU: return "integrated_gpu";
    case VK_PHYSICAL_DEVICE_TYPE_VIRTUAL_GPU: return "virtual_gpu";
    case VK_PHYSICAL_DEVICE_TYPE_CPU: return "cpu";
    default: return "other";
  }
}

const char* vendor_name(std::uint32_t id) {
  switch (id) {
    case 0x10DE: return "NVIDIA";
    case 0x1002: return "AMD";
    case 0x8086: return "Intel";
    case 0x13B5: return "ARM";
    case 0x5143: return "Qualcomm";
    case 0x106B: return "Apple";
    case 0x10005: return "Mesa";
    default: return "unknown";
  }
}

// Driver version encodings differ by vendor (NVIDIA packs 10.8.8.6 bits).
std::string driver_version_string(std::uint32_t vendor, std::uint32_t v) {
  if (vendor == 0x10DE)
    return std::to_string(v >> 22) + "." + std::to_string((v >> 14) & 0xFF) + "." + std::to_string((v >> 6) & 0xFF);
  return version_string(v);
}

}  // namespace

std::string uuid_string(const std::uint8_t (&bytes)[VK_UUID_SIZE]) {
  static const char* kHex = "0123456789abcdef";
  std::string text;
  for (std::size_t i = 0; i < VK_UUID_SIZE; ++i) {
    if (i == 4 || i == 6 || i == 8 || i == 10) text += '-';
    text += kHex[bytes[i] >> 4];
    text += kHex[bytes[i] & 0xF];
  }
  return text;
}

DeviceIdentity device_identity(VkPhysicalDevice device) {
  const bool has_pci = has_device_extension(device, VK_EXT_PCI_BUS_INFO_EXTENSION_NAME);
  VkPhysicalDevicePCIBusInfoPropertiesEXT pci{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_PCI_BUS_INFO_PROPERTIES_EXT};
  VkPhysicalDeviceIDProperties ids{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_ID_PROPERTIES, has_pci ? &pci : nullptr};
  VkPhysicalDeviceProperties2 props2{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_PROPERTIES_2, &ids};
  vkGetPhysicalDeviceProperties2(device, &props2);
  DeviceIdentity identity{props2.properties.deviceName, type_name(props2.properties.deviceType),
                          uuid_string(ids.deviceUUID), uuid_string(ids.driverUUID), ""};
  if (has_pci) {
    char bus[32];
    std::snprintf(bus, sizeof bus, "%04x:%02x:%02x.%x", pci.pciDomain, pci.pciBus, pci.pciDevice, pci.pciFunction);
    identity.pci_bus = bus;
  }
  return identity;
}

std::string version_string(std::uint32_t v) {
  return std::to_string(VK_API_VERSION_MAJOR(v)) + "." + std::to_string(VK_API_VERSION_MINOR(v)) + "." +
         std::to_string(VK_API_VERSION_PATCH(v));
}

nlohmann::ordered_json describe_device(VkPhysicalDevice device, std::uint32_t index) {
  VkPhysicalDeviceDriverProperties driver{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_DRIVER_PROPERTIES};
  VkPhysicalDeviceSubgroupSizeControlProperties size_control{
      VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_SUBGROUP_SIZE_CONTROL_PROPERTIES, &driver};
  VkPhysicalDeviceSubgroupProperties subgroup{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_SUBGROUP_PROPERTIES, &size_control};
  VkPhysicalDeviceProperties2 props2{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_PROPERTIES_2, &subgroup};
  vkGetPhysicalDeviceProperties2(device, &props2);
  const VkPhysicalDeviceProperties& p = props2.properties;

  const bool api13 = p.apiVersion >= VK_API_VERSION_1_3;
  const bool has_clock = has_device_extension(device, VK_KHR_SHADER_CLOCK_EXTENSION_NAME);
  const bool has_exec = has_device_extension(device, VK_KHR_PIPELINE_EXECUTABLE_PROPERTIES_EXTENSION_NAME);
  VkPhysicalDeviceShaderClockFeaturesKHR clock{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_SHADER_CLOCK_FEATURES_KHR};
  VkPhysicalDeviceVulkan13Features v13{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_VULKAN_1_3_FEATURES};
  void* chain = nullptr;
  if (has_clock) { clock.pNext = chain; chain = &clock; }
  if (api13) { v13.pNext = chain; chain = &v13; }
  VkPhysicalDeviceFeatures2 features{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_FEATURES_2, chain};
  vkGetPhysicalDeviceFeatures2(device, &features);

  std::uint32_t family_count = 0;
  vkGetPhysicalDeviceQueueFamilyProperties(device, &family_count, nullptr);
  std::vector<VkQueueFamilyProperties> families(family_count);
  vkGetPhysicalDeviceQueueFamilyProperties(device, &family_count, families.data());
  std::uint32_t timestamp_bits = 0;
  for (const auto& f : families)
    if (f.queueFlags & VK_QUEUE_COMPUTE_BIT) timestamp_bits = std::max(timestamp_bits, f.timestampValidBits);

  VkPhysicalDeviceMemoryProperties memory;
  vkGetPhysicalDeviceMemoryProperties(device, &memory);
  nlohmann::ordered_json heaps = nlohmann::ordered_json::array();
  for (std::uint32_t i = 0; i < memory.memoryHeapCount; ++i)
    heaps.push_back({{"size_bytes", memory.memoryHeaps[i].size},
                     {"device_local", (memory.memoryHeaps[i].flags & VK_MEMORY_HEAP_DEVICE_LOCAL_BIT) != 0}});

  const auto& l = p.limits;
  nlohmann::ordered_json d;
  d["index"] = index;
  d["name"] = p.deviceName;
  d["vendor_id"] = p.vendorID;
  d["vendor"] = vendor_name(p.vendorID);
  d["device_id"] = p.deviceID;
  d["type"] = type_name(p.deviceType);
  const DeviceIdentity identity = device_identity(device);
  d["uuid"] = identity.uuid;
  d["driver_uuid"] = identity.driver_uuid;
  d["pci_bus"] = identity.pci_bus.empty() ? nlohmann::ordered_json(nullptr) : nlohmann::ordered_json(identity.pci_bus);
  d["driver"] = driver.driverName;
  d["driver_info"] = driver.driverInfo;
  d["driver_version"] = driver_version_string(p.vendorID, p.driverVersion);
  d["api_version"] = version_string(p.apiVersion);
  d["subgroup_size"] = subgroup.subgroupSize;
  d["subgroup_size_control"] = {{"supported", api13 && v13.subgroupSizeControl},
                                {"min", size_control.minSubgroupSize},
                                {"max", size_control.maxSubgroupSize}};
  d["timestamp_period_ns"] = l.timestampPeriod;
  d["timestamp_valid_bits"] = timestamp_bits;
  d["shader_clock"] = {{"supported", has_clock},
                       {"subgroup", has_clock && clock.shaderSubgroupClock},
                       {"device", has_clock && clock.shaderDeviceClock}};
  d["pipeline_executable_properties"] = has_exec;
  d["ray_query"] = missing_for_ray_query(device).empty();  // everything --backend ray_query needs
  d["acceleration_structure"] = has_device_extension(device, VK_KHR_ACCELERATION_STRUCTURE_EXTENSION_NAME);
  d["max_workgroup_size"] = {l.maxComputeWorkGroupSize[0], l.maxComputeWorkGroupSize[1], l.maxComputeWorkGroupSize[2]};
  d["max_workgroup_invocations"] = l.maxComputeWorkGroupInvocations;
  d["max_workgroup_count"] = {l.maxComputeWorkGroupCount[0], l.maxComputeWorkGroupCount[1],
                              l.maxComputeWorkGroupCount[2]};
  d["max_shared_memory_bytes"] = l.maxComputeSharedMemorySize;
  d["memory_heaps"] = heaps;
  return d;
}

}  // namespace wbvh
