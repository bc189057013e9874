// Persistent build kernels (ploc.comp, widen.comp): one dispatch runs a
// whole iterative stage. The host launches generously; occupancy discovery
// (as the single trace kernel's, trace/single_kernel.glsl: Sorensen,
// Donaldson et al., OOPSLA 2016) admits the workgroups running at once and
// the others exit, so the device-wide barrier and the look-back below only
// ever wait on workgroups that run. Work is spread by the dense participant
// ids, never by gl_WorkGroupID. The includer declares the Globals buffer
// (binding WBVH_GLOBALS_BINDING) and the push constants `p` with
// discovery_window and discovery_target.
#extension GL_KHR_shader_subgroup_basic : require

layout(std430, binding = WBVH_GLOBALS_BINDING) coherent buffer Globals { uint g[]; };

shared uint participant;   // this workgroup's dense id, or kPollClosed
shared uint participants;  // workgroups admitted by the poll
shared uvec2 lookback_exclusive;  // the look-back's result, for the whole workgroup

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

// Single-pass exclusive prefix sum of one uvec2 per participant, in
// participant order: decoupled look-back (Merrill & Garland 2016). Scan
// number `scan` (counting from 0, the same in every participant) tags the
// participant's slot with 2 scan + 1 once its own sum is there and 2 scan + 2
// once its inclusive prefix is; tags only grow, and a participant cannot
// start scan + 1 before the barrier that every participant reaches after
// this scan. Called by every invocation of the workgroup with its sum.
uvec2 lookback_scan(uint scan, uvec2 sum) {
  if (gl_LocalInvocationIndex == 0u) {
    const uint slot = WBVH_PG_LOOKBACK + participant * WBVH_PG_LOOKBACK_WORDS;
    uvec2 exclusive = uvec2(0u);
    if (participant > 0u) {
      atomicExchange(g[slot + 0u], sum.x);
      atomicExchange(g[slot + 1u], sum.y);
      memoryBarrierBuffer();
      atomicExchange(g[slot + 4u], 2u * scan + 1u);
      for (uint q = participant; q-- > 0u;) {
        const uint other = WBVH_PG_LOOKBACK + q * WBVH_PG_LOOKBACK_WORDS;
        uint tag;
        while ((tag = atomicAdd(g[other + 4u], 0u)) < 2u * scan + 1u) {
        }
        memoryBarrierBuffer();
        const bool inclusive = tag == 2u * scan + 2u;
        exclusive += uvec2(atomicAdd(g[other + (inclusive ? 2u : 0u)], 0u),
                           atomicAdd(g[other + (inclusive ? 3u : 1u)], 0u));
        if (inclusive) break;
      }
    }
    atomicExchange(g[slot + 2u], exclusive.x + sum.x);
    atomicExchange(g[slot + 3u], exclusive.y + sum.y);
    memoryBarrierBuffer();
    atomicExchange(g[slot + 4u], 2u * scan + 2u);
    lookback_exclusive = exclusive;
  }
  barrier();
  return lookback_exclusive;
}

// Exclusive prefix sums of the lanes' values within the workgroup, and the
// workgroup's total in `total` (lane order; a lane's share of the work
// follows its index).
shared uvec2 lane_values[WBVH_WORKGROUP];
uvec2 workgroup_scan(uvec2 value, out uvec2 total) {
  lane_values[gl_LocalInvocationIndex] = value;
  barrier();
  if (gl_LocalInvocationIndex == 0u) {
    uvec2 running = uvec2(0u);
    for (uint i = 0u; i < WBVH_WORKGROUP; ++i) {
      const uvec2 v = lane_values[i];
      lane_values[i] = running;
      running += v;
    }
    lookback_exclusive = running;  // reused as the total's carrier
  }
  barrier();
  total = lookback_exclusive;
  const uvec2 mine = lane_values[gl_LocalInvocationIndex];
  barrier();  // lookback_exclusive is written next by lookback_scan
  return mine;
}
