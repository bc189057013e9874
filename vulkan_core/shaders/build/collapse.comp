#version 460
#extension GL_GOOGLE_include_directive : require
// Bottom-up pass over the binary tree, one invocation per leaf: the second
// child to arrive at a node processes it (no waiting, so it progresses on
// every device). Computes boxes (LBVH has none yet), triangle counts, SAH
// costs and the leaf-collapse decision of build/README.md, step 4.
#include "common/build_common.glsl"

layout(std430, binding = 0) coherent buffer Nodes { BinaryNode nodes[]; };
layout(std430, binding = 1) readonly buffer Parents { uint parents[]; };
layout(std430, binding = 2) coherent buffer Visits { uint visits[]; };  // per internal node, zeroed
layout(std430, binding = 3) coherent buffer Costs { float costs[]; };
layout(std430, binding = 4) coherent buffer PrimCounts { uint prim_counts[]; };
layout(std430, binding = 5) coherent buffer Collapsible { uint collapsible[]; };
layout(std430, binding = 6) buffer Counters { uint openable_count; };
layout(push_constant) uniform Push { CollapseParams p; };

void main() {
  const uint s = global_index();
  if (s >= p.leaf_count) return;
  {
    const BinaryNode leaf = nodes[s];
    precise float cost = p.ci * box_area(vec3(leaf.min_x, leaf.min_y, leaf.min_z), vec3(leaf.max_x, leaf.max_y, leaf.max_z));
    costs[s] = cost;
    prim_counts[s] = 1u;
    collapsible[s] = 1u;
  }
  uint node = s;
  while (node != p.root) {
    const uint parent = parents[node];
    memoryBarrierBuffer();
    if (atomicAdd(visits[parent - p.leaf_count], 1u) == 0u) return;  // the sibling finishes it
    memoryBarrierBuffer();
    const uint left = nodes[parent].left, right = nodes[parent].right;
    const BinaryNode a = nodes[left], b = nodes[right];
    const vec3 lo = min(vec3(a.min_x, a.min_y, a.min_z), vec3(b.min_x, b.min_y, b.min_z));
    const vec3 hi = max(vec3(a.max_x, a.max_y, a.max_z), vec3(b.max_x, b.max_y, b.max_z));
    nodes[parent] = BinaryNode(lo.x, lo.y, lo.z, left, hi.x, hi.y, hi.z, right);
    const float area = box_area(lo, hi);
    const uint prims = prim_counts[left] + prim_counts[right];
    precise float keep = p.ct * area + (costs[left] + costs[right]);
    precise float as_leaf = (p.ci * area) * float(prims);
    const bool collapse = prims <= p.max_leaf_size && as_leaf <= keep;
    costs[parent] = collapse ? as_leaf : keep;
    prim_counts[parent] = prims;
    collapsible[parent] = collapse ? 1u : 0u;
    if (!collapse) atomicAdd(openable_count, 1u);
    node = parent;
  }
}
