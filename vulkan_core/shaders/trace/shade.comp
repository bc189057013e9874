#version 460
// Separated kernels, stage 3: shade the hits of one launch and cast the
// secondary rays of the next.
#extension GL_GOOGLE_include_directive : require
#extension GL_KHR_shader_subgroup_ballot : require
#include "trace/path.glsl"

void main() {
  const uint slot = launch_slot(pc.sample_index, pc.bounce);
  const uint i = gl_WorkGroupID.x * kWorkgroupInvocations + gl_LocalInvocationIndex;
  shade_ray(slot, pc.bounce, pc.sample_index, i, i < slots[slot].ray_count);
}
