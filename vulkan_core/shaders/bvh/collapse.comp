#version 460
#extension GL_GOOGLE_include_directive : require
// LBVH: bottom-up pass over the binary tree, one invocation per leaf (whose
// values leaves.comp wrote): the second child to arrive at a node processes
// it (no waiting, so it progresses on every device). Computes boxes (LBVH
// has none yet), triangle counts, SAH costs and the leaf-collapse decision
// of bvh/README.md, step 4. (PLOC++ does this as it creates the nodes.)
#include "bvh/common.glsl"

layout(std430, binding = 0) coherent buffer Nodes { uvec4 nodes[]; };
layout(std430, binding = 1) readonly buffer Parents { uint parents[]; };
layout(std430, binding = 2) coherent buffer Visits { uint visits[]; };  // per internal node, zeroed
layout(std430, binding = 3) coherent buffer Collapse { uvec2 collapse[]; };
layout(std430, binding = 4) buffer Counters { uint openable_count; };
layout(push_constant) uniform Push { CollapseParams p; };

void main() {
  const uint s = global_index();
  if (s >= p.leaf_count) return;
  uint node = s;
  while (node != p.root) {
    const uint parent = parents[node];
    memoryBarrierBuffer();
    if (atomicAdd(visits[parent - p.leaf_count], 1u) == 0u) return;  // the sibling finishes it
    memoryBarrierBuffer();
    const uint left = nodes[2u * parent].w, right = nodes[2u * parent + 1u].w;
    const vec3 lo = min(uintBitsToFloat(nodes[2u * left].xyz), uintBitsToFloat(nodes[2u * right].xyz));
    const vec3 hi = max(uintBitsToFloat(nodes[2u * left + 1u].xyz), uintBitsToFloat(nodes[2u * right + 1u].xyz));
    nodes[2u * parent] = uvec4(floatBitsToUint(lo), left);
    nodes[2u * parent + 1u] = uvec4(floatBitsToUint(hi), right);
    const uvec2 values = collapse_values(box_area(lo, hi), collapse[left], collapse[right], p.ct, p.ci,
                                         p.max_leaf_size);
    collapse[parent] = values;
    if ((values.y & WBVH_COLLAPSIBLE) == 0u) atomicAdd(openable_count, 1u);
    node = parent;
  }
}
