#version 460
#extension GL_GOOGLE_include_directive : require
// One level of the wide conversion (bvh/README.md, step 5) as one
// dispatch, which the host records many levels ahead, all of the size the
// widest level may need: each lane takes a run of `run` entries, picks their
// children, a single-pass prefix sum (decoupled look-back over workgroup
// tickets) of the internal children and leaf triangles gives each entry its
// next wide nodes and triangle range, and the nodes are written. The
// workgroups beyond the level's entries exit at once, and so does every
// workgroup of the levels recorded beyond the last.
#define WBVH_WORKGROUP WBVH_STRIPE_WORKGROUP
#define WBVH_GLOBALS_BINDING 6
#include "bvh/common.glsl"
#include "bvh/widen.glsl"
#include "bvh/lookback.glsl"

shared uint ticket;

void main() {
  // Levels run only in turn: the last one that ran counted itself.
  if (g[WBVH_PG_WIDEN_LEVELS] != p.level) return;
  const uint level = p.level, parity = level & 1u;
  const uint entries = level == 0u ? 1u : g[WBVH_PG_WIDEN_ENTRIES + parity];
  if (entries == 0u) return;
  const uint next_base = level == 0u ? 1u : g[WBVH_PG_WIDEN_NEXT_BASE + parity];
  const uint triangle_base = level == 0u ? 0u : g[WBVH_PG_WIDEN_TRIANGLE_BASE + parity];
  const uint list = parity * p.capacity, next_list = p.capacity - list;
  const uint groups = ((entries + p.run - 1u) / p.run + WBVH_WORKGROUP - 1u) / WBVH_WORKGROUP;
  if (gl_WorkGroupID.x >= groups) return;
  if (gl_LocalInvocationIndex == 0u) ticket = atomicAdd(g[WBVH_PG_TICKETS + parity], 1u);
  barrier();
  const uint tile = ticket;
  const uint s = min((tile * WBVH_WORKGROUP + gl_LocalInvocationIndex) * p.run, entries);
  const uint e = min(s + p.run, entries);
  uvec2 own = uvec2(0u);  // (internal children, leaf triangles) of the run
  for (uint i = s; i < e; ++i) own += pick_children(i, level == 0u ? p.root : levels[list + i].x);
  uvec2 total;
  const uvec2 in_workgroup = workgroup_scan(own, total);
  const uvec2 before = lookback_scan(level, tile, total) + in_workgroup;
  if (tile == groups - 1u && gl_LocalInvocationIndex == WBVH_WORKGROUP - 1u) {
    const uvec2 sums = before + own;
    const uint next_parity = parity ^ 1u;
    g[WBVH_PG_WIDEN_ENTRIES + next_parity] = sums.x;
    g[WBVH_PG_WIDEN_NEXT_BASE + next_parity] = next_base + sums.x;
    g[WBVH_PG_WIDEN_TRIANGLE_BASE + next_parity] = triangle_base + sums.y;
    g[WBVH_PG_TICKETS + next_parity] = 0u;  // its level before this one has ended
    g[WBVH_PG_WIDEN_LEVELS] = level + 1u;
  }
  uint next = before.x, first = triangle_base + before.y;
  for (uint i = s; i < e; ++i) write_node(i, level == 0u ? 0u : levels[list + i].y, next, first, next_base, next_list);
}
