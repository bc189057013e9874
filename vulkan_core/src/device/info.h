#pragma once
#include <vulkan/vulkan.h>

#include <cstdint>
#include <nlohmann/json.hpp>

namespace wbvh {

// Everything `wbvh info` reports about one physical device (documented in
// docs/json.md, "device"). The same block heads every other JSON document.
nlohmann::ordered_json describe_device(VkPhysicalDevice device, std::uint32_t index);

// "major.minor.patch" of a Vulkan version number.
std::string version_string(std::uint32_t version);

}  // namespace wbvh
