// Single kernel: the whole path tracer of one view (every sample and bounce)
// in one persistent dispatch. A software scheduler runs the stages in order
// (generate, then per bounce traverse and shade) with a device-wide barrier
// between stages. The barrier only makes progress among workgroups that are
// resident at once, so the kernel finds out which are: the host launches
// generously (device/dispatch_size.cpp) and occupancy discovery (Sorensen,
// Donaldson et al., "Portable Inter-Workgroup Barrier Synchronisation for
// GPUs", OOPSLA 2016) admits the workgroups that arrive while its poll is
// open; the others exit at once. All work is spread over the participants
// by their dense ids, never by gl_WorkGroupID.
// Included by the generated stubs of every variant, with and without the
// shader clock (CMakeLists.txt, src/params/variants.json).
#extension GL_GOOGLE_include_directive : require
#extension GL_KHR_shader_subgroup_ballot : require
#extension GL_KHR_shader_subgroup_vote : require
#extension GL_KHR_shader_subgroup_arithmetic : require
#extension GL_EXT_control_flow_attributes : require
#define TRACE_COHERENT coherent
#include "trace/path.glsl"
#include "traversal_variant.glsl"  // the variant's trace_launch (traverse_kernel.glsl)

shared uint participant;   // this workgroup's dense id, or kDiscoveryPollClosed
shared uint participants;  // workgroups admitted by the poll

// Occupancy discovery; false for a workgroup that arrived after the poll
// closed. A workgroup is admitted only while it runs, and an admitted one
// runs until the kernel ends, so the admitted workgroups are co-resident.
// The first to arrive closes the poll once pc.discovery_target workgroups
// arrived (the most the host expects to be resident), or once
// pc.discovery_window polls in a row saw no new arrival. Without that window
// it would close at once, and a CPU driver, which wakes its threads one by
// one, would admit only its first thread's workgroup (correct, but one thread
// doing all the work). Each arrival restarts the window, so the poll closes
// within (launched + 1) windows.
bool join_discovered_workgroups() {
  if (gl_LocalInvocationIndex == 0u) {
    const uint arrived = atomicAdd(globals.discovery_poll, 1u);
    participant = (arrived & kDiscoveryPollClosed) != 0u ? kDiscoveryPollClosed : arrived;
    if (arrived == 0u) {
      uint seen = 1u, quiet = 0u;
      while (seen < pc.discovery_target && quiet < pc.discovery_window) {
        const uint now = atomicAdd(globals.discovery_poll, 0u);
        quiet = now == seen ? quiet + 1u : 0u;
        seen = now;
      }
      // Arrivals before the close got the ids 0 .. count - 1.
      const uint count = atomicOr(globals.discovery_poll, kDiscoveryPollClosed);
      atomicExchange(globals.discovered_workgroups, count);
    }
    if (participant != kDiscoveryPollClosed) {
      uint count = 0u;
      while ((count = atomicAdd(globals.discovered_workgroups, 0u)) == 0u) {
      }
      participants = count;
    }
  }
  barrier();
  return participant != kDiscoveryPollClosed;
}

// Waits until every participant arrived. One invocation per workgroup spins
// on the other participants (never on a lane of its own subgroup); the rest
// wait at the workgroup barrier.
void device_barrier() {
  memoryBarrierBuffer();
  barrier();
  if (gl_LocalInvocationIndex == 0u) {
    const uint generation = atomicAdd(globals.barrier_generation, 0u);
    if (atomicAdd(globals.barrier_arrived, 1u) == participants - 1u) {
      atomicExchange(globals.barrier_arrived, 0u);
      memoryBarrierBuffer();
      atomicAdd(globals.barrier_generation, 1u);
    } else {
      while (atomicAdd(globals.barrier_generation, 0u) == generation) {
      }
    }
    memoryBarrierBuffer();
  }
  barrier();
}

void main() {
  if (!join_discovered_workgroups()) return;
  const uint invocation = participant * kWorkgroupInvocations + gl_LocalInvocationIndex;
  const uint invocations = participants * kWorkgroupInvocations;
  for (uint s = 0u; s < pc.spp; ++s) {
    const uint first_slot = launch_slot(s, 0u);
    if (invocation == 0u) slots[first_slot].ray_count = pc.max_rays;
    for (uint pixel = invocation; pixel < pc.max_rays; pixel += invocations) generate_ray(first_slot, s, pixel);
    device_barrier();
    for (uint bounce = 0u; bounce <= pc.bounces; ++bounce) {
      const uint slot = first_slot + bounce;
      trace_launch(slot, participant, participants);
      device_barrier();
      // Trip counts are the same for every invocation (shade_ray uses subgroup ops).
      const uint ray_count = slots[slot].ray_count;
      for (uint start = 0u; start < ray_count; start += invocations)
        shade_ray(slot, bounce, s, start + invocation, start + invocation < ray_count);
      device_barrier();
    }
  }
}
