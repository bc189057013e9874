#version 460
#extension GL_GOOGLE_include_directive : require
// Exclusive prefix sum, level part 1: each workgroup scans a block of
// WBVH_BUILD_WORKGROUP * 4 elements in place and writes the block's sum;
// the last level (one block) writes the grand total to totals[total_slot].
#include "common/build_common.glsl"

layout(std430, binding = 0) buffer Data { uint data[]; };
layout(std430, binding = 1) writeonly buffer Sums { uint sums[]; };
layout(std430, binding = 2) writeonly buffer Totals { uint totals[]; };
layout(push_constant) uniform Push { ScanParams p; };

shared uint partial[WBVH_BUILD_WORKGROUP];

void main() {
  const uint block = gl_WorkGroupID.y * gl_NumWorkGroups.x + gl_WorkGroupID.x;
  if (block > 0u && block * WBVH_BUILD_WORKGROUP * 4u >= p.count) return;  // padding of a 2D dispatch
  const uint lane = gl_LocalInvocationID.x;
  const uint base = block * WBVH_BUILD_WORKGROUP * 4u + lane * 4u;
  uvec4 v = uvec4(0u);
  for (uint k = 0; k < 4u; ++k)
    if (base + k < p.count) v[k] = data[base + k];
  const uint own = v.x + v.y + v.z + v.w;
  partial[lane] = own;
  barrier();
  for (uint offset = 1u; offset < WBVH_BUILD_WORKGROUP; offset <<= 1) {
    const uint add = lane >= offset ? partial[lane - offset] : 0u;
    barrier();
    partial[lane] += add;
    barrier();
  }
  uint running = partial[lane] - own;
  for (uint k = 0; k < 4u; ++k) {
    if (base + k < p.count) data[base + k] = running;
    running += v[k];
  }
  if (lane == WBVH_BUILD_WORKGROUP - 1u) {
    if (p.write_total != 0u) totals[p.total_slot] = partial[lane];
    else sums[block] = partial[lane];
  }
}
