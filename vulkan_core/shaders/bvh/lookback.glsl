// Single-pass exclusive prefix sum of one uvec2 per workgroup, in the
// order of `id`: decoupled look-back (Merrill & Garland 2016). id is a
// persistent kernel's participant id or a ticket taken from an atomic
// counter, so a workgroup only waits on lower ids, held by workgroups that
// already run (never on gl_WorkGroupID, which a CPU driver may not have
// started). Scan number `scan` (the same in every workgroup) tags the slot
// with 2 scan + 1 once its own sum is there and 2 scan + 2 once its
// inclusive prefix is; tags only grow, as scan + 1 starts only after every
// workgroup finished this scan (a device-wide barrier, or the next
// dispatch). Called by every invocation of the workgroup with its sum.
// The globals `g` (params.h, WBVH_PG_*) are at binding WBVH_GLOBALS_BINDING,
// which the includer defines.
#ifndef WBVH_LOOKBACK_GLSL  // included by the persistent kernels' helpers too
#define WBVH_LOOKBACK_GLSL
layout(std430, binding = WBVH_GLOBALS_BINDING) coherent buffer Globals { uint g[]; };

shared uvec2 lookback_exclusive;  // the look-back's result, for the whole workgroup

uvec2 lookback_scan(uint scan, uint id, uvec2 sum) {
  if (gl_LocalInvocationIndex == 0u) {
    const uint slot = WBVH_PG_LOOKBACK + id * WBVH_PG_LOOKBACK_WORDS;
    uvec2 exclusive = uvec2(0u);
    if (id > 0u) {
      atomicExchange(g[slot + 0u], sum.x);
      atomicExchange(g[slot + 1u], sum.y);
      memoryBarrierBuffer();
      atomicExchange(g[slot + 4u], 2u * scan + 1u);
      for (uint q = id; q-- > 0u;) {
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
#endif  // WBVH_LOOKBACK_GLSL
