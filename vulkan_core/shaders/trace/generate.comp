#version 460
// Separated kernels, stage 1: primary rays of one sample, ray i for pixel i.
#extension GL_GOOGLE_include_directive : require
#extension GL_KHR_shader_subgroup_ballot : require
#include "trace/path.glsl"

void main() {
  const uint slot = launch_slot(pc.sample_index, 0u);
  const uint pixel = gl_WorkGroupID.x * kWorkgroupInvocations + gl_LocalInvocationIndex;
  if (pixel == 0u) slots[slot].ray_count = pc.max_rays;
  if (pixel < pc.max_rays) generate_ray(slot, pc.sample_index, pixel);
}
