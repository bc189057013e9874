// Shader-clock bookkeeping of a traversal launch (TraceSlot.clock_*, read
// by trace/gpu_tracer.cpp): with WBVH_SHADER_CLOCK (traverse_clock.comp,
// single_clock.comp; VK_KHR_shader_clock) the launch's earliest start and
// latest end, else nothing, so kernels for devices without the extension do
// not declare its capability.
#ifndef WBVH_TRACE_CLOCK_GLSL
#define WBVH_TRACE_CLOCK_GLSL

#include "trace/resources.glsl"

#ifdef WBVH_SHADER_CLOCK
// Device clock relative to a per-launch base, so 32-bit values wrap safely.
// The first subgroup to arrive sets the base 2^30 ticks before its own
// reading (odd, so it is never the "unset" 0); every reading of the launch
// then lies within [base, base + 2^32) and subtracts without ambiguity.
uint clock_since_base(uint slot) {
  const uint now = clockRealtime2x32EXT().x;
  const uint candidate = (now - (1u << 30u)) | 1u;
  const uint base = atomicCompSwap(slots[slot].clock_base, 0u, candidate);
  return now - (base == 0u ? candidate : base);
}

void clock_launch_started(uint slot) {
  if (subgroupElect()) atomicMax(slots[slot].clock_start_inv, ~clock_since_base(slot));
}
void clock_launch_ended(uint slot) {
  if (subgroupElect()) atomicMax(slots[slot].clock_end, clock_since_base(slot));
}
#else
void clock_launch_started(uint slot) {}
void clock_launch_ended(uint slot) {}
#endif

#endif
