// The rays of a traversal launch, dealt out to subgroups. A subgroup's first
// batch is static: its workgroup owns the kWorkgroupInvocations rays from
// workgroup * kWorkgroupInvocations on, and hands them to its subgroups
// (lanes many each) through workgroup-shared memory. Later batches come
// from the pool, an atomic counter (TraceSlot.next_ray, on a cache line of
// its own) over the rays after every workgroup's range. A subgroup whose
// first batch starts at or beyond the ray count therefore leaves without
// touching the pool's line (the pool is empty then), and no subgroup fetches
// from a pool that has no rays. `workgroup` and `workgroups` are dense: the
// separated kernel's gl_WorkGroupID and launch, the single kernel's
// participants. Used by every trace_launch (scheduler.glsl, ray_query.glsl).
#ifndef WBVH_TRACE_RAY_POOL_GLSL
#define WBVH_TRACE_RAY_POOL_GLSL

#include "trace/resources.glsl"

shared uint workgroup_dealt;  // rays of this workgroup's static range already dealt

// Called by every invocation of the workgroup before the barrier at the
// launch's start (launch_share_began).
void ray_pool_reset() {
  if (subgroupElect()) atomicExchange(workgroup_dealt, 0u);
}

// The first of the `lanes` rays of this subgroup's static batch, after the
// barrier; subgroup-uniform.
uint static_batch(uint workgroup, uint lanes) {
  uint dealt = 0u;
  if (subgroupElect()) dealt = atomicAdd(workgroup_dealt, lanes);
  return workgroup * kWorkgroupInvocations + subgroupBroadcastFirst(dealt);
}

// Whether the pool holds rays: the launch has more than the static ranges.
bool pool_has_rays(uint ray_count, uint workgroups) { return workgroups * kWorkgroupInvocations < ray_count; }

// The first of `count` rays from the pool; subgroup-uniform.
uint pool_batch(uint slot, uint workgroups, uint count) {
  uint first = 0u;
  if (subgroupElect()) first = atomicAdd(slots[slot].next_ray, count);
  return workgroups * kWorkgroupInvocations + subgroupBroadcastFirst(first);
}

#endif
