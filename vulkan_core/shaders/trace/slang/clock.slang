// Bookkeeping of a traversal launch by the subgroups that traced in it, the
// twin of trace/clock.glsl: a subgroup that traced a ray counts itself
// (TraceSlot.participating_subgroups) and its workgroup once
// (participating_workgroups, a workgroup-shared flag between barriers at the
// launch's start and end) and brackets the launch with the clock
// (TraceSlot.clock_*, read by trace/gpu_tracer.cpp); one that traced none
// touches none of them. The clock is a type, so traverse.slang and
// traverse_clock.slang differ in one type argument.
__exported import resources;

interface IShaderClock {
  static uint now();
  // The launch's earliest start and latest end, from `started` to now.
  static void bracket(uint slot, uint started);
}

struct NoClock : IShaderClock {
  static uint now() { return 0u; }
  static void bracket(uint slot, uint started) {}
}

// VK_KHR_shader_clock, device scope (OpReadClockKHR Device, as GLSL's
// clockRealtime2x32EXT). Only traverse_clock.slang uses it, so only that
// module declares the capability.
struct DeviceClock : IShaderClock {
  static uint now() { return getRealtimeClock().x; }
  // Readings relative to a per-launch base, as in clock.glsl: the first
  // participant to end sets it 2^30 ticks before its own start (odd, so it
  // is never the "unset" 0).
  static void bracket(uint slot, uint started) {
    const uint ended = now();
    const uint candidate = (started - (1u << 30u)) | 1u;
    const uint previous = TraceState.atomic_compare_swap(TraceState.slot_word(slot, kSlotClockBaseWord), 0u, candidate);
    const uint base = previous == 0u ? candidate : previous;
    TraceState.atomic_max(TraceState.slot_word(slot, kSlotClockStartInvWord), ~(started - base));
    TraceState.atomic_max(TraceState.slot_word(slot, kSlotClockEndWord), ended - base);
  }
}

groupshared uint workgroup_traced;  // non-zero once a subgroup of this workgroup traced in the launch

// Starts the workgroup's share of a launch; called by every invocation of
// the workgroup in uniform control flow, before its first fetch.
void launch_share_began() {
  uint previous;
  if (WaveIsFirstLane()) InterlockedExchange(workgroup_traced, 0u, previous);
  GroupMemoryBarrierWithGroupSync();
}

// Ends a subgroup's share of launch `slot`, called as launch_share_began;
// `traced`: subgroup-uniform, whether any of its lanes took a ray;
// `started`: Clock.now() before its first fetch. As in clock.glsl, every
// subgroup takes the flag with an exchange after the barrier, so exactly one
// counts the workgroup.
void launch_share_ended<Clock : IShaderClock>(uint slot, bool traced, uint started) {
  if (traced && WaveIsFirstLane()) {
    InterlockedOr(workgroup_traced, 1u);
    TraceState.atomic_add(TraceState.slot_word(slot, kSlotParticipatingSubgroupsWord), 1u);
    Clock.bracket(slot, started);
  }
  GroupMemoryBarrierWithGroupSync();
  uint previous = 0u;
  if (WaveIsFirstLane()) InterlockedExchange(workgroup_traced, 0u, previous);
  if (previous != 0u) TraceState.atomic_add(TraceState.slot_word(slot, kSlotParticipatingWorkgroupsWord), 1u);
}
