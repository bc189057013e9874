// Separated kernels, stage 2: closest hits of one launch by persistent
// threads. Included by traverse.comp and (with the shader clock) by
// traverse_clock.comp, so devices without VK_KHR_shader_clock get a module
// that does not declare the capability.
#extension GL_GOOGLE_include_directive : require
#extension GL_KHR_shader_subgroup_ballot : require
#extension GL_KHR_shader_subgroup_vote : require
#extension GL_KHR_shader_subgroup_arithmetic : require
#extension GL_EXT_control_flow_attributes : require
#include "trace/scheduler.glsl"

void main() { trace_launch(launch_slot(pc.sample_index, pc.bounce)); }
