#version 460
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
// Radix sort for GPUs (bvh/radix_sort.h), pass part 1: each workgroup counts the digits of its tile in a
// shared histogram, reading the tile in rows of the workgroup's width (each
// row one coalesced load), and stores the counts digit-major for the scan.
#define WBVH_WORKGROUP WBVH_RADIX_WORKGROUP
#include "bvh/common.glsl"

layout(std430, binding = 0) readonly buffer Keys { uint keys[]; };
layout(std430, binding = 1) writeonly buffer Counts { uint counts[]; };
layout(push_constant) uniform Push { RadixParams p; };

shared uint histogram[WBVH_RADIX_DIGITS];

void main() {
  const uint tile = gl_WorkGroupID.y * gl_NumWorkGroups.x + gl_WorkGroupID.x;
  if (tile >= p.blocks) return;  // padding of a 2D dispatch: the whole workgroup
  const uint lane = gl_LocalInvocationIndex;
  for (uint d = lane; d < WBVH_RADIX_DIGITS; d += WBVH_WORKGROUP) histogram[d] = 0u;
  barrier();
  const uint first = tile * WBVH_RADIX_TILE + lane;
  [[unroll]] for (uint i = 0u; i < WBVH_RADIX_ITEMS; ++i) {
    const uint index = first + i * WBVH_WORKGROUP;
    if (index < p.count) atomicAdd(histogram[(keys[index] >> p.shift) & (WBVH_RADIX_DIGITS - 1u)], 1u);
  }
  barrier();
  for (uint d = lane; d < WBVH_RADIX_DIGITS; d += WBVH_WORKGROUP) counts[d * p.blocks + tile] = histogram[d];
}
