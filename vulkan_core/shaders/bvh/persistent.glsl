// Persistent build kernels (ploc.comp, widen.comp): one dispatch runs a
// whole iterative stage. The host launches generously; occupancy discovery
// (as the single trace kernel's, trace/single_kernel.glsl: Sorensen,
// Donaldson et al., OOPSLA 2016) admits the workgroups running at once and
// the others exit, so the device-wide barrier and the look-back
// (bvh/lookback.glsl) only ever wait on workgroups that run. Work is spread by the dense participant
// ids, never by gl_WorkGroupID. The includer defines WBVH_GLOBALS_BINDING
// (bvh/lookback.glsl) and declares the push constants `p` with
// discovery_window and discovery_target.
#extension GL_KHR_shader_subgroup_basic : require

#include "bvh/lookback.glsl"

shared uint participant;   // this workgroup's dense id, or kPollClosed
shared uint participants;  // workgroups admitted by the poll

const uint kPollClosed = 0x80000000u;

// False for a workgroup that arrived after the poll closed. The first to
// arrive closes it once discovery_target arrived (the driver threads, or the
// GPU's resident workgroups) or after discovery_window polls without a new
// arrival (CPU drivers wake their threads one by one).
bool join_discovered_workgroups() {
  if (gl_LocalInvocationIndex == 0u) {
    const uint arrived = atomicAdd(g[WBVH_PG_POLL], 1u);
    participant = (arrived & kPollClosed) != 0u ? kPollClosed : arrived;
    if (arrived == 0u) {
      uint seen = 1u, quiet = 0u;
      while (seen < p.discovery_target && quiet < p.discovery_window) {
        const uint now = atomicAdd(g[WBVH_PG_POLL], 0u);
        quiet = now == seen ? quiet + 1u : 0u;
        seen = now;
      }
      atomicExchange(g[WBVH_PG_DISCOVERED], atomicOr(g[WBVH_PG_POLL], kPollClosed));
    }
    if (participant != kPollClosed) {
      uint count = 0u;
      while ((count = atomicAdd(g[WBVH_PG_DISCOVERED], 0u)) == 0u) {
      }
      participants = count;
    }
  }
  barrier();
  return participant != kPollClosed;
}

// Every participant's earlier writes are visible after it. One invocation
// per workgroup spins; the others wait at the workgroup barrier.
void device_barrier() {
  memoryBarrierBuffer();
  barrier();
  if (gl_LocalInvocationIndex == 0u) {
    const uint generation = atomicAdd(g[WBVH_PG_GENERATION], 0u);
    if (atomicAdd(g[WBVH_PG_ARRIVED], 1u) == participants - 1u) {
      atomicExchange(g[WBVH_PG_ARRIVED], 0u);
      memoryBarrierBuffer();
      atomicAdd(g[WBVH_PG_GENERATION], 1u);
    } else {
      while (atomicAdd(g[WBVH_PG_GENERATION], 0u) == generation) {
      }
    }
    memoryBarrierBuffer();
  }
  barrier();
}

