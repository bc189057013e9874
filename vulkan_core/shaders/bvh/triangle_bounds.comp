#version 460
#extension GL_GOOGLE_include_directive : require
// Per-triangle boxes, and the centroid bounds of all triangles (atomics on
// order-preserving uint images of the floats, params.h: exact and
// order-independent).
#extension GL_KHR_shader_subgroup_arithmetic : require
#include "bvh/common.glsl"

layout(std430, binding = 0) readonly buffer Triangles { Triangle triangles[]; };
layout(std430, binding = 1) writeonly buffer Boxes { Aabb boxes[]; };
layout(std430, binding = 2) buffer Bounds { uint centroid_min_inverted[3]; uint centroid_max[3]; };  // zeroed
layout(push_constant) uniform Push { CountParams p; };

void main() {
  const uint i = global_index();
  vec3 cmin = vec3(1.0 / 0.0), cmax = vec3(-1.0 / 0.0);
  if (i < p.count) {
    const Triangle t = triangles[i];
    const vec3 v0 = vec3(t.v0x, t.v0y, t.v0z), v1 = vec3(t.v1x, t.v1y, t.v1z), v2 = vec3(t.v2x, t.v2y, t.v2z);
    const vec3 lo = min(min(v0, v1), v2), hi = max(max(v0, v1), v2);
    boxes[i] = Aabb(lo.x, lo.y, lo.z, hi.x, hi.y, hi.z);
    precise vec3 c = (lo + hi) * 0.5;
    cmin = c;
    cmax = c;
  }
  cmin = subgroupMin(cmin);
  cmax = subgroupMax(cmax);
  if (subgroupElect()) {
    for (uint a = 0; a < 3; ++a) {
      atomicMax(centroid_min_inverted[a], ~ordered_bits(cmin[a]));
      atomicMax(centroid_max[a], ordered_bits(cmax[a]));
    }
  }
}
