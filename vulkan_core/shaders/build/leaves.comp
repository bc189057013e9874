#version 460
#extension GL_GOOGLE_include_directive : require
// Binary leaves: leaf s holds the triangle at sorted position s.
#include "common/build_common.glsl"

layout(std430, binding = 0) readonly buffer Boxes { Aabb boxes[]; };
layout(std430, binding = 1) readonly buffer Order { uint order[]; };
layout(std430, binding = 2) writeonly buffer Nodes { BinaryNode nodes[]; };
layout(push_constant) uniform Push { CountParams p; };

void main() {
  const uint s = global_index();
  if (s >= p.count) return;
  const uint t = order[s];
  const Aabb b = boxes[t];
  nodes[s] = BinaryNode(b.min_x, b.min_y, b.min_z, t, b.max_x, b.max_y, b.max_z, kInvalidIndex);
}
