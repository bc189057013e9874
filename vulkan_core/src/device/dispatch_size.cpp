#include "device/dispatch_size.h"

#include <algorithm>
#include <cstdlib>
#include <sched.h>
#include <thread>

#include "common/error.h"

namespace wbvh {
namespace {

constexpr std::uint32_t kLlvmpipeMaxThreads = 32;  // LP_MAX_THREADS
constexpr std::uint32_t kNvidiaWarpSize = 32;
constexpr std::uint32_t kCpuLaunchPerThread = 4;
// Polls without a new arrival before the single kernel's discovery poll
// closes (TracePush.discovery_window; why: trace/single_kernel.glsl). A GPU
// starts its resident workgroups within microseconds of each other; a CPU
// driver wakes its threads one after another, tens of microseconds apart and
// more on a loaded machine. Measured on lavapipe: docs/measurement.md.
constexpr std::uint32_t kGpuDiscoveryWindow = 256;
constexpr std::uint32_t kCpuDiscoveryWindow = 1u << 16;

bool is_cpu(const Context& context) { return context.properties().deviceType == VK_PHYSICAL_DEVICE_TYPE_CPU; }

// Compute units and the most invocations resident on one unit, as a vendor
// extension reports them; units 0 where none does.
struct ComputeUnits {
  std::uint32_t units = 0, invocations_per_unit = 0;
};
ComputeUnits compute_units(const Context& context) {
  VkPhysicalDevice device = context.physical_device();
  if (has_device_extension(device, VK_NV_SHADER_SM_BUILTINS_EXTENSION_NAME)) {
    VkPhysicalDeviceShaderSMBuiltinsPropertiesNV sm{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_SHADER_SM_BUILTINS_PROPERTIES_NV};
    VkPhysicalDeviceProperties2 props{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_PROPERTIES_2, &sm};
    vkGetPhysicalDeviceProperties2(device, &props);
    return {sm.shaderSMCount, sm.shaderWarpsPerSM * kNvidiaWarpSize};
  }
  if (has_device_extension(device, VK_AMD_SHADER_CORE_PROPERTIES_EXTENSION_NAME)) {
    VkPhysicalDeviceShaderCorePropertiesAMD core{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_SHADER_CORE_PROPERTIES_AMD};
    VkPhysicalDeviceProperties2 props{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_PROPERTIES_2, &core};
    vkGetPhysicalDeviceProperties2(device, &props);
    return {core.shaderEngineCount * core.shaderArraysPerEngineCount * core.computeUnitsPerShaderArray,
            core.simdPerComputeUnit * core.wavefrontsPerSimd * core.wavefrontSize};
  }
  return {};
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

void OccupancyDiscovery::record(std::uint32_t discovered) {
  fewest = renders == 0 ? discovered : std::min(fewest, discovered);
  most = std::max(most, discovered);
  ++renders;
}

DispatchSize single_kernel_workgroups(const Context& context, std::uint32_t requested, std::uint32_t invocations,
                                      std::uint32_t pixel_groups) {
  DispatchSize size;
  const std::uint32_t max_groups = context.properties().limits.maxComputeWorkGroupCount[0];
  const std::uint32_t window = is_cpu(context) ? kCpuDiscoveryWindow : kGpuDiscoveryWindow;
  if (requested != 0) {
    if (requested > max_groups)
      throw Error("--persistent-workgroups " + std::to_string(requested) + " is more workgroups than the device " +
                      "dispatches at once (" + std::to_string(max_groups) + ")",
                  ExitCode::kUnsupported);
    size.workgroups = requested;
    size.discovery = OccupancyDiscovery{window, requested};
    size.reason = "--persistent-workgroups " + std::to_string(requested) +
                  ": launched as requested; the run fails unless occupancy discovery admits all of them";
    return size;
  }
  if (is_cpu(context)) {
    const std::uint32_t threads = concurrent_cpu_workgroups();
    size.workgroups = kCpuLaunchPerThread * threads;
    size.discovery = OccupancyDiscovery{window, threads};
    size.reason = "CPU device: " + std::to_string(kCpuLaunchPerThread) + " per driver thread (" +
                  std::to_string(threads) + ", LP_NUM_THREADS or the CPU count); occupancy discovery admits " +
                  "those running at once";
  } else if (const ComputeUnits cu = compute_units(context); cu.units > 0) {
    const std::uint32_t per_unit = std::max(1u, (cu.invocations_per_unit + invocations - 1) / invocations);
    size.workgroups = std::min(max_groups, cu.units * per_unit);
    size.discovery = OccupancyDiscovery{window, size.workgroups};
    size.reason = "GPU: " + std::to_string(per_unit) + " per compute unit (" + std::to_string(cu.units) +
                  " with at most " + std::to_string(cu.invocations_per_unit) +
                  " resident invocations each, reported by the driver); occupancy discovery admits those resident";
  } else {
    size.workgroups = std::max(1u, pixel_groups);
    size.discovery = OccupancyDiscovery{window, size.workgroups};
    size.reason = "GPU without a reported compute-unit count: one per " + std::to_string(invocations) +
                  " pixels; occupancy discovery admits those resident";
  }
  return size;
}

DispatchSize traversal_workgroups(const Context& context, std::uint32_t max_rays, std::uint32_t invocations) {
  if (is_cpu(context)) {
    const std::uint32_t threads = concurrent_cpu_workgroups();
    return {threads, "persistent threads on a CPU device: one workgroup per driver thread (" +
                         std::to_string(threads) + ")",
            std::nullopt};
  }
  const std::uint32_t groups = std::min((max_rays + invocations - 1) / invocations,
                                        context.properties().limits.maxComputeWorkGroupCount[0]);
  return {std::max(1u, groups), "persistent threads on a GPU: one invocation per ray of the largest launch",
          std::nullopt};
}

nlohmann::ordered_json to_json(const DispatchSize& size) {
  nlohmann::ordered_json j{{"workgroups", size.workgroups}, {"reason", size.reason}};
  if (size.discovery) {
    const OccupancyDiscovery& d = *size.discovery;
    j["discovery_window"] = d.window;
    j["discovery_target"] = d.target;
    j["discovered_workgroups"] = {{"min", d.fewest}, {"max", d.most}, {"renders", d.renders}};
  }
  return j;
}

}  // namespace wbvh
