// Single kernel in Slang: the whole path tracer of one view (every sample and
// bounce) in one persistent dispatch, the twin of trace/single_kernel.glsl. A
// software scheduler runs the stages in order (generate, then per bounce
// traverse and shade) with a device-wide barrier between stages; the host
// sizes the dispatch so every workgroup is resident (pc.workgroups).
__exported import scheduler;
__exported import path;

static const uint kWorkgroupInvocations = WORKGROUP_X * WORKGROUP_Y;

// Waits until every workgroup arrived. One invocation per workgroup spins on
// the other workgroups (never on a lane of its own subgroup); the rest wait at
// the workgroup barrier.
void device_barrier(uint local_index) {
  DeviceMemoryBarrierWithGroupSync();
  if (local_index == 0u) {
    const uint generation = TraceState.atomic_add(kGlobalsBarrierGenerationWord, 0u);
    if (TraceState.atomic_add(kGlobalsBarrierArrivedWord, 1u) == pc.workgroups - 1u) {
      TraceState.atomic_exchange(kGlobalsBarrierArrivedWord, 0u);
      DeviceMemoryBarrier();
      TraceState.atomic_add(kGlobalsBarrierGenerationWord, 1u);
    } else {
      while (TraceState.atomic_add(kGlobalsBarrierGenerationWord, 0u) == generation) {
      }
    }
    DeviceMemoryBarrier();
  }
  DeviceMemoryBarrierWithGroupSync();
}

void run_single_kernel<Clock : IShaderClock>(uint workgroup, uint local_index) {
  const uint invocation = workgroup * kWorkgroupInvocations + local_index;
  const uint invocations = pc.workgroups * kWorkgroupInvocations;
  for (uint s = 0u; s < pc.spp; ++s) {
    const uint first_slot = launch_slot(s, 0u);
    if (invocation == 0u) state[TraceState.slot_word(first_slot, kSlotRayCountWord)] = pc.max_rays;
    for (uint pixel = invocation; pixel < pc.max_rays; pixel += invocations) generate_ray(first_slot, s, pixel);
    device_barrier(local_index);
    for (uint bounce = 0u; bounce <= pc.bounces; ++bounce) {
      const uint slot = first_slot + bounce;
      trace_launch_any_arity<Clock>(slot);
      device_barrier(local_index);
      // Trip counts are the same for every invocation (shade_ray uses subgroup ops).
      const uint ray_count = TraceState.load(TraceState.slot_word(slot, kSlotRayCountWord));
      for (uint start = 0u; start < ray_count; start += invocations)
        shade_ray(slot, bounce, s, start + invocation, start + invocation < ray_count);
      device_barrier(local_index);
    }
  }
}
