// Separated kernels, stage 2: closest hits of one launch. Included by the
// generated stubs of every variant (CMakeLists.txt, src/params/variants.json),
// with and without the shader clock, so devices without VK_KHR_shader_clock
// get a module that does not declare the capability.
#extension GL_GOOGLE_include_directive : require
#extension GL_KHR_shader_subgroup_ballot : require
#extension GL_KHR_shader_subgroup_vote : require
#extension GL_KHR_shader_subgroup_arithmetic : require
#extension GL_EXT_control_flow_attributes : require
// The variant's trace_launch: generated in its own include directory, it
// includes the variant's traversal and the scheduler, or the driver's.
#include "traversal_variant.glsl"

void main() { trace_launch(launch_slot(pc.sample_index, pc.bounce), gl_WorkGroupID.x, pc.dispatch_workgroups); }
