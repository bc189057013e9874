#version 460
#extension GL_GOOGLE_include_directive : require
// 30-bit Morton codes of triangle centroids in the centroid bounds, and the
// identity permutation the sort carries along (bvh/README.md, step 1). The
// scale 1024 / extent is computed here, correctly rounded; invocation 0
// stores it, and the host checks it against its own.
#include "bvh/common.glsl"

layout(std430, binding = 0) readonly buffer Boxes { Aabb boxes[]; };
layout(std430, binding = 1) writeonly buffer Codes { uint codes[]; };
layout(std430, binding = 2) writeonly buffer Indices { uint indices[]; };
layout(std430, binding = 3) buffer Bounds { uint bounds[WBVH_BOUNDS_WORDS]; };
layout(push_constant) uniform Push { MortonParams p; };

uint spread_bits(uint v) {  // 10 bits -> every third bit
  v = (v * 0x00010001u) & 0xFF0000FFu;
  v = (v * 0x00000101u) & 0x0F00F00Fu;
  v = (v * 0x00000011u) & 0xC30C30C3u;
  v = (v * 0x00000005u) & 0x49249249u;
  return v;
}

// 1024 / extent, correctly rounded (round to nearest even) by long division
// of the significands: GLSL's division need not be exact, and CPU drivers'
// is not. Extents too small for a normal result (or subnormal ones) fall back
// to the division; the host's check then tells.
float axis_scale(float extent) {
  if (!(extent > 0.0)) return 0.0;
  const uint bits = floatBitsToUint(extent);
  const int exponent = int(bits >> 23) - 127;  // extent = 1.m * 2^exponent
  if (exponent <= -126 || exponent >= 10 + 126) return 1024.0 / extent;
  const uint divisor = (bits & 0x7FFFFFu) | 0x800000u;
  // The quotient 2^23 / divisor is in (0.5, 1]: 26 bits of it, the first
  // one its integer part, then the remainder as the sticky bit.
  uint remainder = 0x800000u, quotient = 0u;
  for (uint i = 0u; i < 26u; ++i) {
    quotient <<= 1u;
    if (remainder >= divisor) {
      remainder -= divisor;
      quotient |= 1u;
    }
    remainder <<= 1u;
  }
  // quotient = q * 2^25, q in (0.5, 1]; normalise to 25 bits (24 + round bit).
  int result_exponent = 10 - exponent;  // of 1024 / 1.m, before normalising q
  uint round_bits = 1u;                 // bits below the 24 kept
  if (quotient < (1u << 25u)) {
    result_exponent -= 1;  // q < 1: the leading bit is bit 24
  } else {
    round_bits = 2u;       // q == 1 exactly
  }
  const uint kept = quotient >> round_bits;
  const uint halfway = 1u << (round_bits - 1u);
  const uint below = quotient & ((1u << round_bits) - 1u);
  const bool sticky = remainder != 0u;
  uint significand = kept;
  if (below > halfway || (below == halfway && (sticky || (kept & 1u) != 0u))) ++significand;
  if (significand == (1u << 24u)) {
    significand >>= 1u;
    result_exponent += 1;
  }
  if (result_exponent >= 128 || result_exponent <= -127) return 1024.0 / extent;
  return uintBitsToFloat((uint(result_exponent + 127) << 23u) | (significand & 0x7FFFFFu));
}

void main() {
  const uint i = global_index();
  if (i >= p.count) return;
  const vec3 cmin = vec3(from_ordered_bits(~bounds[0]), from_ordered_bits(~bounds[1]), from_ordered_bits(~bounds[2]));
  const vec3 cmax = vec3(from_ordered_bits(bounds[3]), from_ordered_bits(bounds[4]), from_ordered_bits(bounds[5]));
  precise vec3 extent = cmax - cmin;
  const vec3 scale = vec3(axis_scale(extent.x), axis_scale(extent.y), axis_scale(extent.z));
  if (i == 0u)
    for (uint a = 0u; a < 3u; ++a) bounds[6u + a] = floatBitsToUint(scale[a]);
  const Aabb b = boxes[i];
  precise vec3 c = (vec3(b.min_x, b.min_y, b.min_z) + vec3(b.max_x, b.max_y, b.max_z)) * 0.5;
  precise vec3 t = (c - cmin) * scale;
  // t < 1023 rather than min(uint(t), 1023): defined (1023) where t is NaN (0 * inf).
  const uvec3 q = uvec3(t.x < 1023.0 ? uint(t.x) : 1023u, t.y < 1023.0 ? uint(t.y) : 1023u, t.z < 1023.0 ? uint(t.z) : 1023u);
  codes[i] = (spread_bits(q.x) << 2) | (spread_bits(q.y) << 1) | spread_bits(q.z);
  indices[i] = i;
}
