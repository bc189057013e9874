#version 460
#extension GL_GOOGLE_include_directive : require
// Parent links of a binary tree whose internal nodes are [N, 2N-1).
#include "common/build_common.glsl"

layout(std430, binding = 0) readonly buffer Nodes { BinaryNode nodes[]; };
layout(std430, binding = 1) writeonly buffer Parents { uint parents[]; };
layout(push_constant) uniform Push { CountParams p; };  // count = N

void main() {
  const uint i = global_index();
  if (i + 1u >= p.count) return;
  const uint n = p.count + i;
  parents[nodes[n].left] = n;
  parents[nodes[n].right] = n;
}
