// Shader-clock bookkeeping in Slang, the twin of trace/clock.glsl: the
// launch's earliest start and latest end (TraceSlot.clock_*, read by
// trace/gpu_tracer.cpp) as a type, so traverse.slang and
// traverse_clock.slang differ in one type argument.
__exported import resources;

// Readings of the launch's first start and last end (TraceSlot.clock_*).
interface IShaderClock {
  static void launch_started(uint slot);
  static void launch_ended(uint slot);
}

struct NoClock : IShaderClock {
  static void launch_started(uint slot) {}
  static void launch_ended(uint slot) {}
}

// VK_KHR_shader_clock, device scope (OpReadClockKHR Device, as GLSL's
// clockRealtime2x32EXT). Only traverse_clock.slang uses it, so only that
// module declares the capability.
struct DeviceClock : IShaderClock {
  // Device clock relative to a per-launch base, so 32-bit values wrap safely.
  // The first subgroup to arrive sets the base 2^30 ticks before its own
  // reading (odd, so it is never the "unset" 0); every reading of the launch
  // then lies within [base, base + 2^32) and subtracts without ambiguity.
  static uint since_base(uint slot) {
    const uint now = getRealtimeClock().x;
    const uint candidate = (now - (1u << 30u)) | 1u;
    const uint base = TraceState.atomic_compare_swap(TraceState.slot_word(slot, kSlotClockBaseWord), 0u, candidate);
    return now - (base == 0u ? candidate : base);
  }
  static void launch_started(uint slot) {
    if (WaveIsFirstLane()) TraceState.atomic_max(TraceState.slot_word(slot, kSlotClockStartInvWord), ~since_base(slot));
  }
  static void launch_ended(uint slot) {
    if (WaveIsFirstLane()) TraceState.atomic_max(TraceState.slot_word(slot, kSlotClockEndWord), since_base(slot));
  }
}
