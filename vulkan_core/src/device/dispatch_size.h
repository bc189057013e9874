#pragma once
#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "device/context.h"

namespace wbvh {

// What occupancy discovery of the single kernel found over the renders of a
// run (trace/single_kernel.glsl): the workgroups its poll admitted.
struct OccupancyDiscovery {
  // The poll closes after `window` polls without a new arrival, or once
  // `target` workgroups arrived (TracePush.discovery_*).
  std::uint32_t window = 0, target = 0;
  std::uint32_t fewest = 0, most = 0, renders = 0;
  void record(std::uint32_t discovered);
};

// How many workgroups a persistent dispatch launches, and why (stated in
// JSON); for the single kernel also what occupancy discovery admitted.
struct DispatchSize {
  std::uint32_t workgroups = 1;
  std::string reason;
  std::optional<OccupancyDiscovery> discovery;
};

// Workgroups a CPU driver runs at once: its worker threads. For lavapipe this is
// LP_NUM_THREADS, else the number of CPUs (both capped at llvmpipe's 32);
// no threads at all means the dispatch runs on the submitting thread.
std::uint32_t concurrent_cpu_workgroups();

// The single kernel launches more workgroups than can be co-resident and lets
// occupancy discovery admit those that are (the others exit at once): on a
// CPU driver 4 per driver thread (the thread count is a guess from the
// environment, which the driver may exceed); on a GPU that reports its compute
// units (VK_NV_shader_sm_builtins, VK_AMD_shader_core_properties) as many per
// unit as its most resident invocations allow; on other GPUs one per
// `pixel_groups` (a workgroup per `invocations` pixels, the most the kernel
// can use). The discovery target is the driver threads on a CPU, else every
// workgroup launched. `requested` (0 = no request) launches that many
// instead, and the run fails unless all of them are admitted
// (GpuTracer::render).
DispatchSize single_kernel_workgroups(const Context& context, std::uint32_t requested, std::uint32_t invocations,
                                      std::uint32_t pixel_groups);

// Persistent traversal of the separated kernels: lanes fetch rays until none
// are left, so any count is correct; one workgroup per driver thread on a CPU
// (more only adds empty workgroups), one invocation per ray on a GPU.
DispatchSize traversal_workgroups(const Context& context, std::uint32_t max_rays, std::uint32_t invocations);

nlohmann::ordered_json to_json(const DispatchSize& size);

}  // namespace wbvh
