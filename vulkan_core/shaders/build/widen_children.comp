#version 460
#extension GL_GOOGLE_include_directive : require
// Wide conversion, level part 1: the children of each wide node of this
// level (open the largest-area openable child until `arity` children), and
// how many internal children and leaf triangles each has (scanned next).
#include "common/build_common.glsl"

layout(std430, binding = 0) readonly buffer Level { uvec2 level[]; };  // (binary node, wide node)
layout(std430, binding = 1) readonly buffer Nodes { BinaryNode nodes[]; };
layout(std430, binding = 2) readonly buffer Collapsible { uint collapsible[]; };
layout(std430, binding = 3) readonly buffer PrimCounts { uint prim_counts[]; };
layout(std430, binding = 4) writeonly buffer Children { uint children[]; };  // arity per entry
layout(std430, binding = 5) writeonly buffer InternalCounts { uint internal_counts[]; };
layout(std430, binding = 6) writeonly buffer TriangleCounts { uint triangle_counts[]; };
layout(push_constant) uniform Push { WidenParams p; };

bool openable(uint n) { return n >= p.leaf_count && collapsible[n] == 0u; }

float node_area(uint n) {
  const BinaryNode b = nodes[n];
  return box_area(vec3(b.min_x, b.min_y, b.min_z), vec3(b.max_x, b.max_y, b.max_z));
}

void main() {
  const uint e = global_index();
  if (e >= p.entries) return;
  const uint b = level[e].x;
  uint list[8];
  uint count = 1u;
  list[0] = b;
  if (openable(b)) {
    list[0] = nodes[b].left;
    list[1] = nodes[b].right;
    count = 2u;
    while (count < p.arity) {
      uint best = count;
      float best_area = 0.0;
      for (uint c = 0u; c < count; ++c) {
        if (!openable(list[c])) continue;
        const float area = node_area(list[c]);
        if (best == count || area > best_area) {
          best = c;
          best_area = area;
        }
      }
      if (best == count) break;
      const uint opened = list[best];
      list[best] = nodes[opened].left;
      list[count++] = nodes[opened].right;
    }
  }
  uint internal = 0u, tris = 0u;
  for (uint c = 0u; c < p.arity; ++c) {
    children[e * p.arity + c] = c < count ? list[c] : kInvalidIndex;
    if (c >= count) continue;
    if (openable(list[c])) ++internal;
    else tris += prim_counts[list[c]];
  }
  internal_counts[e] = internal;
  triangle_counts[e] = tris;
}
