// The rays of a traversal launch, dealt out to subgroups: the twin of
// trace/ray_pool.glsl. A subgroup's first batch is static (its workgroup's
// range, dealt through workgroup-shared memory), later ones come from the
// pool (TraceSlot.next_ray, on a cache line of its own) over the rays after
// every workgroup's range, so a subgroup whose first batch is empty never
// touches the pool's line.
__exported import resources;

groupshared uint workgroup_dealt;  // rays of this workgroup's static range already dealt

// Called by every invocation of the workgroup before the barrier at the
// launch's start (launch_share_began).
void ray_pool_reset() {
  uint previous;
  if (WaveIsFirstLane()) InterlockedExchange(workgroup_dealt, 0u, previous);
}

// The first of the `lanes` rays of this subgroup's static batch, after the
// barrier; subgroup-uniform.
uint static_batch(uint workgroup, uint lanes) {
  uint dealt = 0u;
  if (WaveIsFirstLane()) InterlockedAdd(workgroup_dealt, lanes, dealt);
  return workgroup * kWorkgroupInvocations + WaveReadLaneFirst(dealt);
}

// Whether the pool holds rays: the launch has more than the static ranges.
bool pool_has_rays(uint ray_count, uint workgroups) { return workgroups * kWorkgroupInvocations < ray_count; }

// The first of `count` rays from the pool; subgroup-uniform.
uint pool_batch(uint slot, uint workgroups, uint count) {
  uint first = 0u;
  if (WaveIsFirstLane()) first = TraceState.atomic_add(TraceState.slot_word(slot, kSlotNextRayWord), count);
  return workgroups * kWorkgroupInvocations + WaveReadLaneFirst(first);
}
