#version 460
#extension GL_GOOGLE_include_directive : require
// Exclusive prefix sum, level part 2: adds each block's scanned offset.
#include "bvh/common.glsl"

layout(std430, binding = 0) buffer Data { uint data[]; };
layout(std430, binding = 1) readonly buffer Sums { uint sums[]; };
layout(push_constant) uniform Push { ScanParams p; };

void main() {
  const uint block = gl_WorkGroupID.y * gl_NumWorkGroups.x + gl_WorkGroupID.x;
  if (block > 0u && block * WBVH_BUILD_WORKGROUP * 4u >= p.count) return;  // padding of a 2D dispatch
  const uint base = block * WBVH_BUILD_WORKGROUP * 4u + gl_LocalInvocationID.x * 4u;
  const uint add = sums[block];
  for (uint k = 0; k < 4u; ++k)
    if (base + k < p.count) data[base + k] += add;
}
