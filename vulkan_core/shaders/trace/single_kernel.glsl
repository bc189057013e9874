// Single kernel: the whole path tracer of one view (every sample and bounce)
// in one persistent dispatch. A software scheduler runs the stages in order
// (generate, then per bounce traverse and shade) with a device-wide barrier
// between stages. The barrier only makes progress when every workgroup of the
// dispatch is resident at once, so the host sizes the dispatch for that
// (trace/dispatch_size.cpp) and passes the count in pc.workgroups.
// Included by single.comp and, with the shader clock, single_clock.comp; with
// WBVH_RAY_QUERY (single_ray_query*.comp) the driver traverses.
#extension GL_GOOGLE_include_directive : require
#extension GL_KHR_shader_subgroup_ballot : require
#extension GL_KHR_shader_subgroup_vote : require
#extension GL_KHR_shader_subgroup_arithmetic : require
#extension GL_EXT_control_flow_attributes : require
#define TRACE_COHERENT coherent
#include "trace/path.glsl"
#ifdef WBVH_RAY_QUERY
#include "trace/ray_query.glsl"  // the driver's traversal (--backend ray_query)
#else
#include "trace/scheduler.glsl"
#endif

// Waits until every workgroup arrived. One invocation per workgroup spins on
// the other workgroups (never on a lane of its own subgroup); the rest wait at
// the workgroup barrier.
void device_barrier() {
  memoryBarrierBuffer();
  barrier();
  if (gl_LocalInvocationIndex == 0u) {
    const uint generation = atomicAdd(globals.barrier_generation, 0u);
    if (atomicAdd(globals.barrier_arrived, 1u) == pc.workgroups - 1u) {
      atomicExchange(globals.barrier_arrived, 0u);
      memoryBarrierBuffer();
      atomicAdd(globals.barrier_generation, 1u);
    } else {
      while (atomicAdd(globals.barrier_generation, 0u) == generation) {
      }
    }
    memoryBarrierBuffer();
  }
  barrier();
}

void main() {
  const uint invocation = gl_WorkGroupID.x * kWorkgroupInvocations + gl_LocalInvocationIndex;
  const uint invocations = pc.workgroups * kWorkgroupInvocations;
  for (uint s = 0u; s < pc.spp; ++s) {
    const uint first_slot = launch_slot(s, 0u);
    if (invocation == 0u) slots[first_slot].ray_count = pc.max_rays;
    for (uint pixel = invocation; pixel < pc.max_rays; pixel += invocations) generate_ray(first_slot, s, pixel);
    device_barrier();
    for (uint bounce = 0u; bounce <= pc.bounces; ++bounce) {
      const uint slot = first_slot + bounce;
      trace_launch(slot);
      device_barrier();
      // Trip counts are the same for every invocation (shade_ray uses subgroup ops).
      const uint ray_count = slots[slot].ray_count;
      for (uint start = 0u; start < ray_count; start += invocations)
        shade_ray(slot, bounce, s, start + invocation, start + invocation < ray_count);
      device_barrier();
    }
  }
}
