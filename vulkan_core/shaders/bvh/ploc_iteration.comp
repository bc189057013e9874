#version 460
#extension GL_GOOGLE_include_directive : require
#extension GL_KHR_shader_subgroup_arithmetic : require
// One PLOC++ iteration (bvh/README.md, step 3) as two dispatches, which the
// host records many iterations ahead, all of the first iteration's size:
// phase 0 the nearest neighbours, phase 1 counting, a single-pass prefix
// sum (decoupled look-back over workgroup tickets), merge and compaction
// fused. Each lane walks a stripe of `stripe` positions; the workgroups
// beyond the current list exit at once, and so does every workgroup of the
// iterations recorded beyond the last.
#define WBVH_WORKGROUP WBVH_STRIPE_WORKGROUP
#define WBVH_GLOBALS_BINDING 4
#include "bvh/common.glsl"

layout(std430, binding = 0) coherent buffer Clusters { uint clusters[]; };  // two lists of N: by parity
layout(std430, binding = 1) coherent buffer Nodes { uvec4 nodes[]; };
layout(std430, binding = 2) coherent buffer Collapse { uvec2 collapse[]; };
layout(std430, binding = 3) coherent buffer Nearest { uint nearest[]; };
layout(push_constant) uniform Push { PlocParams p; };

#include "bvh/lookback.glsl"
#include "bvh/ploc_nearest.glsl"
#include "bvh/ploc_step.glsl"

shared uint ticket;

void main() {
  // Iterations run only in turn: the last one that ran counted itself.
  if (g[WBVH_PG_PLOC_ITERATIONS] != p.iteration) return;
  const uint n = p.count, parity = p.iteration & 1u;
  const uint count = p.iteration == 0u ? n : g[WBVH_PG_PLOC_COUNT + parity];
  if (count <= 1u) return;
  const uint list = parity * n, next_list = n - list;
  if (p.phase == 0u) {
    const uint s = min(global_index() * p.stripe, count), e = min(s + p.stripe, count);
    nearest_neighbours(list, count, s, e);
    return;
  }
  const uint groups = ((count + p.stripe - 1u) / p.stripe + WBVH_WORKGROUP - 1u) / WBVH_WORKGROUP;
  if (gl_WorkGroupID.x >= groups) return;
  if (gl_LocalInvocationIndex == 0u) ticket = atomicAdd(g[WBVH_PG_TICKETS + parity], 1u);
  barrier();
  const uint tile = ticket;
  const uint s = min((tile * WBVH_WORKGROUP + gl_LocalInvocationIndex) * p.stripe, count);
  const uint e = min(s + p.stripe, count);
  const uvec2 own = count_pairs(s, e);
  uvec2 total;
  const uvec2 in_workgroup = workgroup_scan(own, total);
  const uvec2 before = lookback_scan(p.iteration, tile, total) + in_workgroup;
  if (tile == groups - 1u && gl_LocalInvocationIndex == WBVH_WORKGROUP - 1u) {
    const uint next_parity = parity ^ 1u;
    g[WBVH_PG_PLOC_COUNT + next_parity] = count - (before.x + own.x);
    g[WBVH_PG_TICKETS + next_parity] = 0u;  // its iteration before this one has ended
    g[WBVH_PG_PLOC_ITERATIONS] = p.iteration + 1u;
  }
  uint openable = merge_and_compact(list, next_list, 2u * n - count, s, e, before);
  openable = subgroupAdd(openable);
  if (subgroupElect() && openable > 0u) atomicAdd(g[WBVH_PG_PLOC_OPENABLE], openable);
}
