#pragma once
#include <vulkan/vulkan.h>

#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>

namespace wbvh {

// What tells one physical device from another, also across processes and APIs: its
// deviceUUID (NVIDIA's equals the GPU UUID nvidia-smi prints after "GPU-"), the driver's
// driverUUID and the PCI address "dddd:bb:dd.f" (VK_EXT_pci_bus_info; empty without it).
// `type` as `wbvh info` names it (discrete_gpu, integrated_gpu, virtual_gpu, cpu, other).
struct DeviceIdentity {
  std::string name, type, uuid, driver_uuid, pci_bus;
};
DeviceIdentity device_identity(VkPhysicalDevice device);

// 16 bytes as lowercase hex in 8-4-4-4-12 groups.
std::string uuid_string(const std::uint8_t (&bytes)[VK_UUID_SIZE]);

// Everything `wbvh info` reports about one physical device (documented in
// docs/json.md, "device"). The same block heads every other JSON document.
nlohmann::ordered_json describe_device(VkPhysicalDevice device, std::uint32_t index);

// "major.minor.patch" of a Vulkan version number.
std::string version_string(std::uint32_t version);

}  // namespace wbvh
