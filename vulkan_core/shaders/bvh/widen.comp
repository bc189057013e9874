#version 460
#extension GL_GOOGLE_include_directive : require
// Wide conversion and layout (bvh/README.md, step 5) in one persistent
// dispatch, level by level, top down: each lane takes a run of the level's
// entries, picks their children (open the largest-area openable entry until
// there are kArity), and a single-pass prefix sum (decoupled look-back) of
// the internal children and leaf triangles gives every entry its next
// wide nodes and its triangle range in the README's breadth-first order;
// then the nodes are written and a device-wide barrier ends the level. The
// arity is a specialization constant, so the entry list lives in registers.
#define WBVH_WORKGROUP WBVH_STRIPE_WORKGROUP
#define WBVH_GLOBALS_BINDING 6
#include "bvh/common.glsl"

#include "bvh/widen.glsl"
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
    for (uint i = s; i < e; ++i) own += pick_children(i, level == 0u ? p.root : levels[list + i].x);
    uvec2 total;
    const uvec2 in_workgroup = workgroup_scan(own, total);
    const uvec2 before = lookback_scan(level, participant, total) + in_workgroup;
    if (participant == participants - 1u && gl_LocalInvocationIndex == WBVH_WORKGROUP - 1u) {
      const uvec2 sums = before + own;
      const uint parity = (level + 1u) & 1u;
      atomicExchange(g[WBVH_PG_WIDEN_ENTRIES + parity], sums.x);
      atomicExchange(g[WBVH_PG_WIDEN_NEXT_BASE + parity], next_base + sums.x);
      atomicExchange(g[WBVH_PG_WIDEN_TRIANGLE_BASE + parity], triangle_base + sums.y);
    }
    uint next = before.x, first = triangle_base + before.y;
    for (uint i = s; i < e; ++i) write_node(i, level == 0u ? 0u : levels[list + i].y, next, first, next_base, next_list);
    device_barrier();
    ++level;
    entries = atomicAdd(g[WBVH_PG_WIDEN_ENTRIES + (level & 1u)], 0u);
    next_base = atomicAdd(g[WBVH_PG_WIDEN_NEXT_BASE + (level & 1u)], 0u);
    triangle_base = atomicAdd(g[WBVH_PG_WIDEN_TRIANGLE_BASE + (level & 1u)], 0u);
  }
  if (lane == 0u) atomicExchange(g[WBVH_PG_WIDEN_LEVELS], level);
}
