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

std::uint32_t ceil_div(std::uint32_t items, std::uint32_t per_group) {
  return static_cast<std::uint32_t>((std::uint64_t{items} + per_group - 1) / per_group);
}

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

Residency device_residency(const Context& context) {
  Residency r;
  r.cpu = is_cpu(context);
  r.max_workgroups = context.properties().limits.maxComputeWorkGroupCount[0];
  if (r.cpu) {
    r.cpu_threads = concurrent_cpu_workgroups();
  } else {
    const ComputeUnits cu = compute_units(context);
    r.units = cu.units;
    r.invocations_per_unit = cu.invocations_per_unit;
  }
  return r;
}

DispatchSize single_kernel_workgroups(const Context& context, std::uint32_t requested, std::uint32_t invocations,
                                      std::uint32_t pixel_groups) {
  DispatchSize size;
  const Residency residency = device_residency(context);
  const std::uint32_t max_groups = residency.max_workgroups;
  const std::uint32_t window = residency.cpu ? kCpuDiscoveryWindow : kGpuDiscoveryWindow;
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
  if (residency.cpu) {
    const std::uint32_t threads = residency.cpu_threads;
    size.workgroups = kCpuLaunchPerThread * threads;
    size.discovery = OccupancyDiscovery{window, threads};
    size.reason = "CPU device: " + std::to_string(kCpuLaunchPerThread) + " per driver thread (" +
                  std::to_string(threads) + ", LP_NUM_THREADS or the CPU count); occupancy discovery admits " +
                  "those running at once";
  } else if (residency.units > 0) {
    const std::uint32_t per_unit = std::max(1u, ceil_div(residency.invocations_per_unit, invocations));
    size.workgroups = std::min(max_groups, residency.units * per_unit);
    size.discovery = OccupancyDiscovery{window, size.workgroups};
    size.reason = "GPU: " + std::to_string(per_unit) + " per compute unit (" + std::to_string(residency.units) +
                  " with at most " + std::to_string(residency.invocations_per_unit) +
                  " resident invocations each, reported by the driver); occupancy discovery admits those resident";
  } else {
    size.workgroups = std::max(1u, pixel_groups);
    size.discovery = OccupancyDiscovery{window, size.workgroups};
    size.reason = "GPU without a reported compute-unit count: one per " + std::to_string(invocations) +
                  " pixels; occupancy discovery admits those resident";
  }
  return size;
}

DispatchSize traversal_workgroups(const Residency& residency, std::uint32_t requested, std::uint32_t max_rays,
                                  std::uint32_t invocations) {
  if (requested != 0) {
    if (requested > residency.max_workgroups)
      throw Error("--persistent-workgroups " + std::to_string(requested) + " is more workgroups than the device " +
                      "dispatches at once (" + std::to_string(residency.max_workgroups) + ")",
                  ExitCode::kUnsupported);
    return {requested, "--persistent-workgroups " + std::to_string(requested) + ": launched as requested",
            std::nullopt};
  }
  const std::uint32_t ray_groups = std::max(1u, ceil_div(max_rays, invocations));
  std::uint32_t resident = 0;
  std::string why;
  if (residency.cpu) {
    resident = residency.cpu_threads;
    why = "CPU device: one workgroup per driver thread (" + std::to_string(resident) + ")";
  } else if (residency.units > 0) {
    const std::uint32_t per_unit = std::max(1u, ceil_div(residency.invocations_per_unit, invocations));
    resident = residency.units * per_unit;
    why = "GPU: " + std::to_string(per_unit) + " per compute unit (" + std::to_string(residency.units) +
          " with at most " + std::to_string(residency.invocations_per_unit) +
          " resident invocations each, reported by the driver)";
  } else {
    resident = std::max(1u, kUnreportedResidentInvocations / invocations);
    why = "GPU without a reported compute-unit count: at most " + std::to_string(kUnreportedResidentInvocations) +
          " invocations (more than such GPUs keep resident)";
  }
  const std::uint32_t groups = std::min({resident, ray_groups, std::max(1u, residency.max_workgroups)});
  if (groups < resident) why += ", fewer as the largest launch's rays need no more";
  return {groups, "persistent threads, what the device holds resident: " + why, std::nullopt};
}

void Participation::record(std::uint32_t participants) {
  fewest = launches == 0 ? participants : std::min(fewest, participants);
  most = std::max(most, participants);
  ++launches;
}

nlohmann::ordered_json to_json(const DispatchSize& size) {
  nlohmann::ordered_json j{{"workgroups", size.workgroups}, {"reason", size.reason}};
  if (size.discovery) {
    const OccupancyDiscovery& d = *size.discovery;
    j["discovery_window"] = d.window;
    j["discovery_target"] = d.target;
    j["discovered_workgroups"] = {{"min", d.fewest}, {"max", d.most}, {"renders", d.renders}};
  }
  if (size.subgroups_per_workgroup != 0) {
    j["launched_subgroups"] = std::uint64_t{size.workgroups} * size.subgroups_per_workgroup;
    const auto range = [](const Participation& p) {
      return nlohmann::ordered_json{{"min", p.fewest}, {"max", p.most}, {"launches", p.launches}};
    };
    j["participating_subgroups"] = range(size.participating_subgroups);
    j["participating_workgroups"] = range(size.participating_workgroups);
  }
  return j;
}

}  // namespace wbvh
