// Single kernel in Slang: the whole path tracer of one view (every sample and
// bounce) in one persistent dispatch, the twin of trace/single_kernel.glsl. A
// software scheduler runs the stages in order (generate, then per bounce
// traverse and shade) with a device-wide barrier between stages, among the
// workgroups that occupancy discovery found co-resident (see the GLSL twin).
__exported import scheduler;
__exported import path;

groupshared uint participant;   // this workgroup's dense id, or kDiscoveryPollClosed
groupshared uint participants;  // workgroups admitted by the poll

// Occupancy discovery, as join_discovered_workgroups in the GLSL twin (whose
// comment says when the poll closes and why it waits);
// false for a workgroup that arrived after the poll closed.
bool join_discovered_workgroups(uint local_index) {
  if (local_index == 0u) {
    const uint arrived = TraceState.atomic_add(kGlobalsDiscoveryPollWord, 1u);
    participant = (arrived & kDiscoveryPollClosed) != 0u ? kDiscoveryPollClosed : arrived;
    if (arrived == 0u) {
      uint seen = 1u, quiet = 0u;
      while (seen < pc.discovery_target && quiet < pc.discovery_window) {
        const uint now = TraceState.atomic_add(kGlobalsDiscoveryPollWord, 0u);
        quiet = now == seen ? quiet + 1u : 0u;
        seen = now;
      }
      // Arrivals before the close got the ids 0 .. count - 1.
      const uint count = TraceState.atomic_or(kGlobalsDiscoveryPollWord, kDiscoveryPollClosed);
      TraceState.atomic_exchange(kGlobalsDiscoveredWorkgroupsWord, count);
    }
    if (participant != kDiscoveryPollClosed) {
      uint count = 0u;
      while ((count = TraceState.atomic_add(kGlobalsDiscoveredWorkgroupsWord, 0u)) == 0u) {
      }
      participants = count;
    }
  }
  GroupMemoryBarrierWithGroupSync();
  return participant != kDiscoveryPollClosed;
}

// Waits until every participant arrived. One invocation per workgroup spins
// on the other participants (never on a lane of its own subgroup); the rest
// wait at the workgroup barrier.
void device_barrier(uint local_index) {
  DeviceMemoryBarrierWithGroupSync();
  if (local_index == 0u) {
    const uint generation = TraceState.atomic_add(kGlobalsBarrierGenerationWord, 0u);
    if (TraceState.atomic_add(kGlobalsBarrierArrivedWord, 1u) == participants - 1u) {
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

// `workgroup_id` is unused: the work goes by the participants' dense ids.
void single_kernel_main<Clock : IShaderClock>(uint local_index, uint workgroup_id) {
  if (!join_discovered_workgroups(local_index)) return;
  const uint invocation = participant * kWorkgroupInvocations + local_index;
  const uint invocations = participants * kWorkgroupInvocations;
  for (uint s = 0u; s < pc.spp; ++s) {
    const uint first_slot = launch_slot(s, 0u);
    if (invocation == 0u) state[TraceState.slot_word(first_slot, kSlotRayCountWord)] = pc.max_rays;
    for (uint pixel = invocation; pixel < pc.max_rays; pixel += invocations) generate_ray(first_slot, s, pixel);
    device_barrier(local_index);
    for (uint bounce = 0u; bounce <= pc.bounces; ++bounce) {
      const uint slot = first_slot + bounce;
      trace_launch_any_arity<Clock>(slot, participant, participants);
      device_barrier(local_index);
      // Trip counts are the same for every invocation (shade_ray uses subgroup ops).
      const uint ray_count = TraceState.load(TraceState.slot_word(slot, kSlotRayCountWord));
      for (uint start = 0u; start < ray_count; start += invocations)
        shade_ray(slot, bounce, s, start + invocation, start + invocation < ray_count);
      device_barrier(local_index);
    }
  }
}
