#version 460
#extension GL_GOOGLE_include_directive : require
// PLOC++ step 3: the nodes of one iteration, one invocation each, with
// their leaf-collapse values (bvh/README.md, step 4: both children are
// older, so theirs are final).
#extension GL_KHR_shader_subgroup_arithmetic : require
#include "bvh/common.glsl"

layout(std430, binding = 0) readonly buffer Merges { uvec2 merges[]; };
layout(std430, binding = 1) buffer Nodes { uvec4 nodes[]; };
layout(std430, binding = 2) buffer Collapse { uvec2 collapse[]; };
layout(std430, binding = 3) buffer Counters { uint openable_count; };
layout(push_constant) uniform Push { PlocParams p; };  // count = nodes made

void main() {
  const uint k = global_index();
  uint openable = 0u;
  if (k < p.count) {
    const uint left = merges[k].x, right = merges[k].y, node = p.next_node + k;
    const vec3 lo = min(uintBitsToFloat(nodes[2u * left].xyz), uintBitsToFloat(nodes[2u * right].xyz));
    const vec3 hi = max(uintBitsToFloat(nodes[2u * left + 1u].xyz), uintBitsToFloat(nodes[2u * right + 1u].xyz));
    nodes[2u * node] = uvec4(floatBitsToUint(lo), left);
    nodes[2u * node + 1u] = uvec4(floatBitsToUint(hi), right);
    const uvec2 values = collapse_values(box_area(lo, hi), collapse[left], collapse[right], p.ct, p.ci,
                                         p.max_leaf_size);
    collapse[node] = values;
    openable = (values.y & WBVH_COLLAPSIBLE) == 0u ? 1u : 0u;
  }
  openable = subgroupAdd(openable);
  if (subgroupElect() && openable > 0u) atomicAdd(openable_count, openable);
}
