#version 460
#extension GL_GOOGLE_include_directive : require
#extension GL_KHR_shader_subgroup_arithmetic : require
// Exclusive prefix sum, level part 1: each workgroup scans a block of
// WBVH_BUILD_WORKGROUP * 4 elements in place and writes the block's sum;
// the last level (one block) writes the grand total to totals[total_slot].
// Subgroup scans keep the workgroup barriers to two (CPU drivers pay for
// each one).
#include "bvh/common.glsl"

layout(std430, binding = 0) buffer Data { uint data[]; };
layout(std430, binding = 1) writeonly buffer Sums { uint sums[]; };
layout(std430, binding = 2) writeonly buffer Totals { uint totals[]; };
layout(push_constant) uniform Push { ScanParams p; };

shared uint subgroup_offsets[WBVH_BUILD_WORKGROUP];
shared uint block_total;

void main() {
  const uint block = gl_WorkGroupID.y * gl_NumWorkGroups.x + gl_WorkGroupID.x;
  if (block > 0u && block * WBVH_BUILD_WORKGROUP * 4u >= p.count) return;  // padding of a 2D dispatch
  const uint base = block * WBVH_BUILD_WORKGROUP * 4u + gl_LocalInvocationID.x * 4u;
  uvec4 v = uvec4(0u);
  for (uint k = 0; k < 4u; ++k)
    if (base + k < p.count) v[k] = data[base + k];
  const uint own = v.x + v.y + v.z + v.w;
  const uint in_subgroup = subgroupExclusiveAdd(own);
  const uint subgroup_sum = subgroupAdd(own);
  if (subgroupElect()) subgroup_offsets[gl_SubgroupID] = subgroup_sum;
  barrier();
  if (gl_SubgroupID == 0u) {
    uint carry = 0u;
    for (uint first = 0u; first < gl_NumSubgroups; first += gl_SubgroupSize) {
      const uint s = first + gl_SubgroupInvocationID;
      const uint sum = s < gl_NumSubgroups ? subgroup_offsets[s] : 0u;
      const uint offset = carry + subgroupExclusiveAdd(sum);
      if (s < gl_NumSubgroups) subgroup_offsets[s] = offset;
      carry += subgroupAdd(sum);
    }
    if (subgroupElect()) block_total = carry;
  }
  barrier();
  uint running = subgroup_offsets[gl_SubgroupID] + in_subgroup;
  for (uint k = 0; k < 4u; ++k) {
    if (base + k < p.count) data[base + k] = running;
    running += v[k];
  }
  if (gl_LocalInvocationID.x == 0u) {
    if (p.write_total != 0u) totals[p.total_slot] = block_total;
    else sums[block] = block_total;
  }
}
