#version 460
#extension GL_GOOGLE_include_directive : require
// Radix sort for CPU drivers (bvh/radix_sort.h), pass part 2: each
// invocation moves its chunk's keys (in order, so the sort is stable) to the
// offsets the digit-major scan gave it.
#include "bvh/common.glsl"

layout(std430, binding = 0) readonly buffer KeysIn { uint keys_in[]; };
layout(std430, binding = 1) readonly buffer ValuesIn { uint values_in[]; };
layout(std430, binding = 2) writeonly buffer KeysOut { uint keys_out[]; };
layout(std430, binding = 3) writeonly buffer ValuesOut { uint values_out[]; };
layout(std430, binding = 4) readonly buffer Offsets { uint offsets[]; };
layout(push_constant) uniform Push { RadixParams p; };

void main() {
  const uint chunk = global_index();
  if (chunk >= p.blocks) return;
  uint next[WBVH_RADIX_DIGITS];
  for (uint d = 0; d < WBVH_RADIX_DIGITS; ++d) next[d] = offsets[d * p.blocks + chunk];
  const uint begin = chunk * p.chunk_size, end = min(begin + p.chunk_size, p.count);
  for (uint i = begin; i < end; ++i) {
    const uint key = keys_in[i];
    const uint slot = next[(key >> p.shift) & (WBVH_RADIX_DIGITS - 1u)]++;
    keys_out[slot] = key;
    values_out[slot] = values_in[i];
  }
}
