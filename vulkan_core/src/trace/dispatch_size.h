#pragma once
#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>

#include "device/context.h"

namespace wbvh {

// How many workgroups a persistent dispatch gets, and why (stated in JSON).
struct DispatchSize {
  std::uint32_t workgroups = 1;
  std::string reason;
};

// Workgroups a CPU driver runs at once: its worker threads. For lavapipe this is
// LP_NUM_THREADS, else the number of CPUs (both capped at llvmpipe's 32);
// no threads at all means the dispatch runs on the submitting thread.
std::uint32_t concurrent_cpu_workgroups();

// The single kernel's device-wide barrier makes progress only if every
// workgroup is resident at once: on a CPU driver at most one workgroup per
// driver thread; on GPUs one per compute unit where the device says how many
// it has (VK_NV_shader_sm_builtins, VK_AMD_shader_core_properties), else 1.
// `requested` (0 = no request) is capped at that count.
DispatchSize resident_workgroups(const Context& context, std::uint32_t requested);

// Persistent traversal of the separated kernels: lanes fetch rays until none
// are left, so any count is correct; one workgroup per driver thread on a CPU
// (more only adds empty workgroups), one invocation per ray on a GPU.
DispatchSize traversal_workgroups(const Context& context, std::uint32_t max_rays, std::uint32_t invocations);

nlohmann::ordered_json to_json(const DispatchSize& size);

}  // namespace wbvh
