#version 460
#extension GL_GOOGLE_include_directive : require
// Binary leaves: leaf s holds the triangle at sorted position s; its
// leaf-collapse values (bvh/README.md, step 4), and the initial PLOC++
// cluster list C[s] = s.
#include "bvh/common.glsl"

layout(std430, binding = 0) readonly buffer Boxes { Aabb boxes[]; };
layout(std430, binding = 1) readonly buffer Order { uint order[]; };
layout(std430, binding = 2) writeonly buffer Nodes { uvec4 nodes[]; };
layout(std430, binding = 3) writeonly buffer Collapse { uvec2 collapse[]; };
layout(std430, binding = 4) writeonly buffer Clusters { uint clusters[]; };
layout(push_constant) uniform Push { LeafParams p; };

void main() {
  const uint s = global_index();
  if (s >= p.count) return;
  const uint t = order[s];
  const Aabb b = boxes[t];
  const vec3 lo = vec3(b.min_x, b.min_y, b.min_z), hi = vec3(b.max_x, b.max_y, b.max_z);
  nodes[2u * s] = uvec4(floatBitsToUint(lo), t);
  nodes[2u * s + 1u] = uvec4(floatBitsToUint(hi), kInvalidIndex);
  precise float cost = p.ci * box_area(lo, hi);
  collapse[s] = uvec2(floatBitsToUint(cost), 1u | WBVH_COLLAPSIBLE);
  clusters[s] = s;
}
