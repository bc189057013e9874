#version 460
#extension GL_GOOGLE_include_directive : require
// Radix sort for CPU drivers (bvh/radix_sort.h), pass part 1: each
// invocation counts the digits of its chunk of `chunk_size` consecutive keys
// in a private histogram, stored digit-major for the scan.
#include "bvh/common.glsl"

layout(std430, binding = 0) readonly buffer Keys { uint keys[]; };
layout(std430, binding = 1) writeonly buffer Counts { uint counts[]; };
layout(push_constant) uniform Push { RadixParams p; };

void main() {
  const uint chunk = global_index();
  if (chunk >= p.blocks) return;
  uint histogram[WBVH_RADIX_DIGITS];
  for (uint d = 0; d < WBVH_RADIX_DIGITS; ++d) histogram[d] = 0u;
  const uint begin = chunk * p.chunk_size, end = min(begin + p.chunk_size, p.count);
  for (uint i = begin; i < end; ++i) ++histogram[(keys[i] >> p.shift) & (WBVH_RADIX_DIGITS - 1u)];
  for (uint d = 0; d < WBVH_RADIX_DIGITS; ++d) counts[d * p.blocks + chunk] = histogram[d];
}
