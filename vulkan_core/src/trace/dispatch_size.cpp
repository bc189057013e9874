#include "trace/dispatch_size.h"

#include <algorithm>
#include <cstdlib>
#include <sched.h>
#include <thread>

namespace wbvh {
namespace {

constexpr std::uint32_t kLlvmpipeMaxThreads = 32;  // LP_MAX_THREADS

bool is_cpu(const Context& context) { return context.properties().deviceType == VK_PHYSICAL_DEVICE_TYPE_CPU; }

// Compute units the device reports through a vendor extension, or 0.
std::uint32_t compute_units(const Context& context) {
  VkPhysicalDevice device = context.physical_device();
  if (has_device_extension(device, VK_NV_SHADER_SM_BUILTINS_EXTENSION_NAME)) {
    VkPhysicalDeviceShaderSMBuiltinsPropertiesNV sm{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_SHADER_SM_BUILTINS_PROPERTIES_NV};
    VkPhysicalDeviceProperties2 props{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_PROPERTIES_2, &sm};
    vkGetPhysicalDeviceProperties2(device, &props);
    return sm.shaderSMCount;
  }
  if (has_device_extension(device, VK_AMD_SHADER_CORE_PROPERTIES_EXTENSION_NAME)) {
    VkPhysicalDeviceShaderCorePropertiesAMD core{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_SHADER_CORE_PROPERTIES_AMD};
    VkPhysicalDeviceProperties2 props{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_PROPERTIES_2, &core};
    vkGetPhysicalDeviceProperties2(device, &props);
    return core.shaderEngineCount * core.shaderArraysPerEngineCount * core.computeUnitsPerShaderArray;
  }
  return 0;
}

}  // namespace

std::uint32_t concurrent_cpu_workgroups() {
  if (const char* env = std::getenv("LP_NUM_THREADS"); env && *env)
    return std::clamp<std::uint32_t>(static_cast<std::uint32_t>(std::strtoul(env, nullptr, 10)), 1,
                                     kLlvmpipeMaxThreads);
  // The smaller of the online CPUs and those this process may run on: never
  // more than the driver starts.
  std::uint32_t cpus = std::max(1u, std::thread::hardware_concurrency());
  cpu_set_t set;
  if (sched_getaffinity(0, sizeof(set), &set) == 0) cpus = std::min<std::uint32_t>(cpus, CPU_COUNT(&set));
  return std::clamp<std::uint32_t>(cpus, 1, kLlvmpipeMaxThreads);
}

DispatchSize resident_workgroups(const Context& context, std::uint32_t requested) {
  DispatchSize size;
  std::uint32_t resident = 1;
  if (is_cpu(context)) {
    resident = concurrent_cpu_workgroups();
    size.reason = "CPU device: at most one workgroup per driver thread (" + std::to_string(resident) +
                  ", LP_NUM_THREADS or the CPU count) runs concurrently";
  } else if (const std::uint32_t units = compute_units(context); units > 0) {
    resident = units;
    size.reason = "GPU: one workgroup per compute unit (" + std::to_string(units) +
                  " reported by the driver) is resident whatever the kernel's occupancy";
  } else {
    size.reason = "GPU without a reported compute-unit count: only 1 workgroup is surely resident";
  }
  size.workgroups = requested == 0 ? resident : std::min(requested, resident);
  if (requested > resident)
    size.reason += "; --persistent-workgroups " + std::to_string(requested) + " capped so the barrier completes";
  else if (requested != 0)
    size.reason += "; --persistent-workgroups " + std::to_string(requested) + " as requested";
  return size;
}

DispatchSize traversal_workgroups(const Context& context, std::uint32_t max_rays, std::uint32_t invocations) {
  if (is_cpu(context)) {
    const std::uint32_t threads = concurrent_cpu_workgroups();
    return {threads, "persistent threads on a CPU device: one workgroup per driver thread (" +
                         std::to_string(threads) + ")"};
  }
  const std::uint32_t groups = std::min((max_rays + invocations - 1) / invocations,
                                        context.properties().limits.maxComputeWorkGroupCount[0]);
  return {std::max(1u, groups), "persistent threads on a GPU: one invocation per ray of the largest launch"};
}

nlohmann::ordered_json to_json(const DispatchSize& size) {
  return {{"workgroups", size.workgroups}, {"reason", size.reason}};
}

}  // namespace wbvh
