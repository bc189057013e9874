#version 460
#extension GL_GOOGLE_include_directive : require
#extension GL_KHR_shader_subgroup_arithmetic : require
// PLOC++ (Benthin et al. 2022; bvh/README.md, step 3) in one persistent
// dispatch: every iteration is nearest neighbours, a device-wide barrier,
// then counting, a single-pass prefix sum (decoupled look-back) and the
// merge with compaction, fused, and another barrier; the loop runs until
// one cluster is left, so the host never waits inside it. The list is split
// evenly over the participants' lanes, a stripe each, in order, so each
// lane's new nodes and list positions follow from the creators and removed
// positions before its stripe. Each new node gets its leaf-collapse values
// (step 4) at once: both children are older, so theirs are final.
#define WBVH_WORKGROUP WBVH_STRIPE_WORKGROUP
#define WBVH_GLOBALS_BINDING 4
#include "bvh/common.glsl"

layout(std430, binding = 0) coherent buffer Clusters { uint clusters[]; };  // two lists of N: by parity
layout(std430, binding = 1) coherent buffer Nodes { uvec4 nodes[]; };
layout(std430, binding = 2) coherent buffer Collapse { uvec2 collapse[]; };
layout(std430, binding = 3) coherent buffer Nearest { uint nearest[]; };
layout(push_constant) uniform Push { PlocParams p; };

#include "bvh/persistent.glsl"
#include "bvh/ploc_nearest.glsl"
#include "bvh/ploc_step.glsl"

void main() {
  if (!join_discovered_workgroups()) return;
  const uint n = p.count;
  const uint lane = participant * WBVH_WORKGROUP + gl_LocalInvocationIndex;
  const uint lanes = participants * WBVH_WORKGROUP;
  uint count = n, iteration = 0u;
  while (count > 1u) {
    const uint list = (iteration & 1u) * n, next_list = n - list;
    const uint next_node = 2u * n - count;  // every merge made one node and removed one cluster
    const uint stripe = max((count + lanes - 1u) / lanes, kRadius);
    const uint s = min(lane * stripe, count), e = min(s + stripe, count);
    nearest_neighbours(list, count, s, e);
    device_barrier();

    const uvec2 own = count_pairs(s, e);
    uvec2 total;
    const uvec2 in_workgroup = workgroup_scan(own, total);
    const uvec2 before = lookback_scan(iteration, participant, total) + in_workgroup;
    if (participant == participants - 1u && gl_LocalInvocationIndex == WBVH_WORKGROUP - 1u)
      atomicExchange(g[WBVH_PG_PLOC_COUNT + ((iteration + 1u) & 1u)], count - (before.x + own.x));
    uint openable = merge_and_compact(list, next_list, next_node, s, e, before);
    openable = subgroupAdd(openable);
    if (subgroupElect() && openable > 0u) atomicAdd(g[WBVH_PG_PLOC_OPENABLE], openable);
    device_barrier();
    ++iteration;
    count = atomicAdd(g[WBVH_PG_PLOC_COUNT + (iteration & 1u)], 0u);
  }
  if (lane == 0u) atomicExchange(g[WBVH_PG_PLOC_ITERATIONS], iteration);
}
