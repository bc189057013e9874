#version 460
#extension GL_GOOGLE_include_directive : require
// One level of the CWBVH encoder (bvh/cwbvh_encode.h) as one dispatch,
// which the host records as many levels ahead as the wide tree may have
// plus one, all of the same size (as widen_level.comp): each lane takes a run of entries (at least `run`,
// the level spread over every workgroup launched) and counts
// their internal children and leaf triangles, a single-pass prefix sum
// (decoupled look-back over workgroup tickets) gives each entry its child
// nodes and triangle range, and the nodes are written. Every workgroup exits
// at once until the wide conversion has ended (it is recorded after each of
// the conversion's batches), beyond the level's entries, and in the levels
// recorded beyond the last.
#define WBVH_WORKGROUP WBVH_STRIPE_WORKGROUP
#define WBVH_GLOBALS_BINDING 5
#include "bvh/common.glsl"
#include "bvh/cwbvh_encode.glsl"

// The wide conversion's globals (widen_level.comp): it has ended when its
// last level made no entries.
layout(std430, binding = 6) readonly buffer WidenGlobals { uint widen_state[]; };

shared uint ticket;

void main() {
  if (widen_state[WBVH_PG_WIDEN_ENTRIES + (widen_state[WBVH_PG_WIDEN_LEVELS] & 1u)] != 0u) return;
  // Levels run only in turn: the last one that ran counted itself.
  if (g[WBVH_PG_CWBVH_LEVELS] != p.level) return;
  const uint level = p.level, parity = level & 1u;
  const uint entries = level == 0u ? 1u : g[WBVH_PG_CWBVH_ENTRIES + parity];
  if (entries == 0u) return;
  const uint next_base = level == 0u ? 1u : g[WBVH_PG_CWBVH_NEXT_BASE + parity];
  const uint triangle_base = level == 0u ? 0u : g[WBVH_PG_CWBVH_TRIANGLE_BASE + parity];
  const uint list = parity * p.capacity, next_list = p.capacity - list;
  // Runs of at least p.run entries, spread over every workgroup launched.
  const uint lanes = gl_NumWorkGroups.x * WBVH_WORKGROUP;
  const uint run = max(p.run, (entries + lanes - 1u) / lanes);
  const uint groups = ((entries + run - 1u) / run + WBVH_WORKGROUP - 1u) / WBVH_WORKGROUP;
  if (gl_WorkGroupID.x >= groups) return;
  if (gl_LocalInvocationIndex == 0u) ticket = atomicAdd(g[WBVH_PG_TICKETS + parity], 1u);
  barrier();
  const uint tile = ticket;
  const uint s = min((tile * WBVH_WORKGROUP + gl_LocalInvocationIndex) * run, entries);
  const uint e = min(s + run, entries);
  uvec2 own = uvec2(0u);  // (internal children, leaf triangles) of the run
  for (uint i = s; i < e; ++i) own += entry_counts(level == 0u ? 0u : levels[list + i].y);
  uvec2 total;
  const uvec2 in_workgroup = workgroup_scan(own, total);
  const uvec2 before = lookback_scan(level, tile, total) + in_workgroup;
  if (tile == groups - 1u && gl_LocalInvocationIndex == WBVH_WORKGROUP - 1u) {
    const uvec2 sums = before + own;
    const uint next_parity = parity ^ 1u;
    g[WBVH_PG_CWBVH_ENTRIES + next_parity] = sums.x;
    g[WBVH_PG_CWBVH_NEXT_BASE + next_parity] = next_base + sums.x;
    g[WBVH_PG_CWBVH_TRIANGLE_BASE + next_parity] = triangle_base + sums.y;
    g[WBVH_PG_TICKETS + next_parity] = 0u;  // its level before this one has ended
    g[WBVH_PG_CWBVH_LEVELS] = level + 1u;
  }
  uint next = before.x, first = triangle_base + before.y;
  for (uint i = s; i < e; ++i) {
    const uvec2 entry = level == 0u ? uvec2(0u) : levels[list + i];
    write_node(entry.x, entry.y, next, first, next_base, next_list);
  }
  flush_statistics();
}
