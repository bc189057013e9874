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

    // The lower end of a mutual pair creates the node, the higher one is removed.
    uvec2 own = uvec2(0u);  // (creators, removed) in the stripe
    for (uint i = s; i < e; ++i) {
      const uint j = nearest[i];
      if (nearest[j] == i) own += j > i ? uvec2(1u, 0u) : uvec2(0u, 1u);
    }
    uvec2 total;
    const uvec2 in_workgroup = workgroup_scan(own, total);
    const uvec2 before = lookback_scan(iteration, total) + in_workgroup;
    if (participant == participants - 1u && gl_LocalInvocationIndex == WBVH_WORKGROUP - 1u)
      atomicExchange(g[WBVH_PG_PLOC_COUNT + ((iteration + 1u) & 1u)], count - (before.x + own.x));

    uint merge = before.x, position = s - before.y, openable = 0u;
    for (uint i = s; i < e; ++i) {
      const uint j = nearest[i];
      const bool mutual = nearest[j] == i;
      if (mutual && j < i) continue;
      uint cluster = clusters[list + i];
      if (mutual) {
        const uint left = cluster, right = clusters[list + j], node = next_node + merge++;
        const vec3 lo = box_min(uintBitsToFloat(nodes[2u * left].xyz), uintBitsToFloat(nodes[2u * right].xyz));
        const vec3 hi = box_max(uintBitsToFloat(nodes[2u * left + 1u].xyz), uintBitsToFloat(nodes[2u * right + 1u].xyz));
        nodes[2u * node] = uvec4(floatBitsToUint(lo), left);
        nodes[2u * node + 1u] = uvec4(floatBitsToUint(hi), right);
        const uvec2 values = collapse_values(box_area(lo, hi), collapse[left], collapse[right], p.ct, p.ci,
                                             p.max_leaf_size);
        collapse[node] = values;
        openable += (values.y & WBVH_COLLAPSIBLE) == 0u ? 1u : 0u;
        cluster = node;
      }
      clusters[next_list + position++] = cluster;
    }
    openable = subgroupAdd(openable);
    if (subgroupElect() && openable > 0u) atomicAdd(g[WBVH_PG_PLOC_OPENABLE], openable);
    device_barrier();
    ++iteration;
    count = atomicAdd(g[WBVH_PG_PLOC_COUNT + (iteration & 1u)], 0u);
  }
  if (lane == 0u) atomicExchange(g[WBVH_PG_PLOC_ITERATIONS], iteration);
}
