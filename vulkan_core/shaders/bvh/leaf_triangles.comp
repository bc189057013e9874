#version 460
#extension GL_GOOGLE_include_directive : require
// The reordered triangles, one slot per invocation: the slot's leaf starts
// at the nearest recorded slot at or before it (widen.comp), and the
// rank-th triangle of the leaf's binary subtree in depth-first order, left
// first, is found by descending with the subtrees' triangle counts.
#include "bvh/common.glsl"

layout(std430, binding = 0) readonly buffer LeafRoots { uint leaf_roots[]; };  // kInvalidIndex but at first slots
layout(std430, binding = 1) readonly buffer Nodes { uvec4 nodes[]; };
layout(std430, binding = 2) readonly buffer Collapse { uvec2 collapse[]; };
layout(std430, binding = 3) readonly buffer Triangles { Triangle triangles[]; };
layout(std430, binding = 4) writeonly buffer OutTriangles { Triangle out_triangles[]; };
layout(std430, binding = 5) writeonly buffer OutIds { uint out_ids[]; };
layout(push_constant) uniform Push { CountParams p; };  // count = N

void main() {
  const uint u = global_index();
  if (u >= p.count) return;
  uint first = u;
  while (leaf_roots[first] == kInvalidIndex) --first;
  uint node = leaf_roots[first], rank = u - first;
  while (node >= p.count) {
    const uint left = nodes[2u * node].w;
    const uint left_prims = collapse[left].y & ~WBVH_COLLAPSIBLE;
    if (rank < left_prims) {
      node = left;
    } else {
      rank -= left_prims;
      node = nodes[2u * node + 1u].w;
    }
  }
  const uint t = nodes[2u * node].w;
  out_triangles[u] = triangles[t];
  out_ids[u] = t;
}
