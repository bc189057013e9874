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

// Subgroups or workgroups that traced a ray in a traversal launch, fewest
// and most over the launches of a run that had rays
// (TraceSlot.participating_subgroups, participating_workgroups).
struct Participation {
  std::uint32_t fewest = 0, most = 0, launches = 0;
  void record(std::uint32_t participants);
};

// How many workgroups a persistent dispatch launches, and why (stated in
// JSON); for the single kernel also what occupancy discovery admitted; for
// both modes the subgroups and workgroups that took part in each traversal
// launch.
struct DispatchSize {
  std::uint32_t workgroups = 1;
  std::string reason;
  std::optional<OccupancyDiscovery> discovery;
  std::uint32_t subgroups_per_workgroup = 0;  // 0: not known (not stated in JSON)
  Participation participating_subgroups, participating_workgroups;
};

// What a device tells about how many invocations it keeps resident.
struct Residency {
  bool cpu = false;
  std::uint32_t cpu_threads = 0;  // CPU device: its driver threads
  // GPU: compute units and the most invocations resident on one, as a
  // vendor extension reports them; 0 units where none does.
  std::uint32_t units = 0, invocations_per_unit = 0;
  std::uint32_t max_workgroups = 0;  // maxComputeWorkGroupCount[0]
};
Residency device_residency(const Context& context);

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
// are left, so any count is correct, and launching more than is resident
// only adds workgroups that start after the pool is empty. So it launches
// what the device holds resident, never more than the largest launch's rays
// need: one workgroup per driver thread on a CPU; on a GPU that reports its
// compute units as many per unit as its most resident invocations allow; on
// other GPUs one per `invocations` rays up to kUnreportedResidentInvocations.
// `requested` (0 = no request) launches exactly that many
// (--persistent-workgroups, e.g. to compare against a per-ray launch).
DispatchSize traversal_workgroups(const Residency& residency, std::uint32_t requested, std::uint32_t max_rays,
                                  std::uint32_t invocations);

// The bound for GPUs that report no compute units: more invocations than
// any such GPU keeps resident (the largest reporting ones, H100 and MI300X,
// hold 270,336 and about 600,000), so on those the launch is as before,
// one invocation per ray, up to this many.
constexpr std::uint32_t kUnreportedResidentInvocations = 1u << 20;

nlohmann::ordered_json to_json(const DispatchSize& size);

}  // namespace wbvh
