#version 460
#extension GL_GOOGLE_include_directive : require
// 30-bit Morton codes of triangle centroids in the centroid bounds, and the
// identity permutation the sort carries along (bvh/README.md, step 1), with
// the scale morton_scale.comp computed.
#include "bvh/common.glsl"

layout(std430, binding = 0) readonly buffer Boxes { Aabb boxes[]; };
layout(std430, binding = 1) writeonly buffer Codes { uint codes[]; };
layout(std430, binding = 2) writeonly buffer Indices { uint indices[]; };
layout(std430, binding = 3) readonly buffer Bounds { uint bounds[WBVH_BOUNDS_WORDS]; };
layout(push_constant) uniform Push { MortonParams p; };

uint spread_bits(uint v) {  // 10 bits -> every third bit
  v = (v * 0x00010001u) & 0xFF0000FFu;
  v = (v * 0x00000101u) & 0x0F00F00Fu;
  v = (v * 0x00000011u) & 0xC30C30C3u;
  v = (v * 0x00000005u) & 0x49249249u;
  return v;
}

void main() {
  const uint i = global_index();
  if (i >= p.count) return;
  const vec3 cmin = vec3(from_ordered_bits(~bounds[0]), from_ordered_bits(~bounds[1]), from_ordered_bits(~bounds[2]));
  const vec3 scale = uintBitsToFloat(uvec3(bounds[6], bounds[7], bounds[8]));
  const Aabb b = boxes[i];
  precise vec3 c = (vec3(b.min_x, b.min_y, b.min_z) + vec3(b.max_x, b.max_y, b.max_z)) * 0.5;
  precise vec3 t = (c - cmin) * scale;
  // t < 1023 rather than min(uint(t), 1023): defined (1023) where t is NaN (0 * inf).
  const uvec3 q = uvec3(t.x < 1023.0 ? uint(t.x) : 1023u, t.y < 1023.0 ? uint(t.y) : 1023u, t.z < 1023.0 ? uint(t.z) : 1023u);
  codes[i] = (spread_bits(q.x) << 2) | (spread_bits(q.y) << 1) | spread_bits(q.z);
  indices[i] = i;
}
