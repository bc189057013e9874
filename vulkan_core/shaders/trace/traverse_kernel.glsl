// Separated kernels, stage 2: closest hits of one launch by persistent
// threads. Included by traverse.comp and (with the shader clock) by
// traverse_clock.comp, so devices without VK_KHR_shader_clock get a module
// that does not declare the capability; with WBVH_RAY_QUERY
// (traverse_ray_query*.comp) the driver traverses.
#extension GL_GOOGLE_include_directive : require
#extension GL_KHR_shader_subgroup_ballot : require
#extension GL_KHR_shader_subgroup_vote : require
#extension GL_KHR_shader_subgroup_arithmetic : require
#extension GL_EXT_control_flow_attributes : require
#ifdef WBVH_RAY_QUERY
#include "trace/ray_query.glsl"  // the driver's traversal (--backend ray_query)
#else
#include "trace/scheduler.glsl"
#endif

void main() { trace_launch(launch_slot(pc.sample_index, pc.bounce)); }
