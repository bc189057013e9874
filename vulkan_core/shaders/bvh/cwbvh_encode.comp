#version 460
#extension GL_GOOGLE_include_directive : require
// The CWBVH encoder (bvh/cwbvh_encode.h) in one persistent dispatch, level
// by level, top down, as the wide conversion (widen.comp): each lane takes a
// run of the level's entries and counts their internal children and leaf
// triangles, a single-pass prefix sum (decoupled look-back) gives every
// entry its child nodes and triangle range in the host encoder's
// breadth-first order, then the nodes are written and a device-wide
// barrier ends the level.
#define WBVH_WORKGROUP WBVH_STRIPE_WORKGROUP
#define WBVH_GLOBALS_BINDING 5
#include "bvh/common.glsl"
#include "bvh/cwbvh_encode.glsl"
#include "bvh/persistent.glsl"

void main() {
  if (!join_discovered_workgroups()) return;
  const uint lane = participant * WBVH_WORKGROUP + gl_LocalInvocationIndex;
  const uint lanes = participants * WBVH_WORKGROUP;
  uint entries = 1u, next_base = 1u, triangle_base = 0u, level = 0u;
  while (entries > 0u) {
    const uint list = (level & 1u) * p.capacity, next_list = p.capacity - list;
    const uint run = (entries + lanes - 1u) / lanes;
    const uint s = min(lane * run, entries), e = min(s + run, entries);
    uvec2 own = uvec2(0u);  // (internal children, leaf triangles) of the run
    for (uint i = s; i < e; ++i) own += entry_counts(level == 0u ? 0u : levels[list + i].y);
    uvec2 total;
    const uvec2 in_workgroup = workgroup_scan(own, total);
    const uvec2 before = lookback_scan(level, participant, total) + in_workgroup;
    if (participant == participants - 1u && gl_LocalInvocationIndex == WBVH_WORKGROUP - 1u) {
      const uvec2 sums = before + own;
      const uint parity = (level + 1u) & 1u;
      atomicExchange(g[WBVH_PG_CWBVH_ENTRIES + parity], sums.x);
      atomicExchange(g[WBVH_PG_CWBVH_NEXT_BASE + parity], next_base + sums.x);
      atomicExchange(g[WBVH_PG_CWBVH_TRIANGLE_BASE + parity], triangle_base + sums.y);
    }
    uint next = before.x, first = triangle_base + before.y;
    for (uint i = s; i < e; ++i) {
      const uvec2 entry = level == 0u ? uvec2(0u) : levels[list + i];
      write_node(entry.x, entry.y, next, first, next_base, next_list);
    }
    device_barrier();
    ++level;
    entries = atomicAdd(g[WBVH_PG_CWBVH_ENTRIES + (level & 1u)], 0u);
    next_base = atomicAdd(g[WBVH_PG_CWBVH_NEXT_BASE + (level & 1u)], 0u);
    triangle_base = atomicAdd(g[WBVH_PG_CWBVH_TRIANGLE_BASE + (level & 1u)], 0u);
  }
  flush_statistics();
  if (lane == 0u) atomicExchange(g[WBVH_PG_CWBVH_LEVELS], level);
}
