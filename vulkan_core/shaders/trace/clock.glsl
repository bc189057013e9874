// Bookkeeping of a traversal launch by the subgroups that traced in it
// (TraceSlot.participating_subgroups, participating_workgroups and clock_*,
// read by trace/gpu_tracer.cpp). A subgroup that traced no ray (it started
// after the pool was empty) touches none: it neither counts nor stretches the
// launch's clock span. A workgroup counts once if any of its subgroups
// traced: a workgroup-shared flag between a barrier at the launch's start
// and one at its end, the only points every invocation of the workgroup
// reaches (never inside the persistent loop). With WBVH_SHADER_CLOCK (traverse_clock.comp,
// single_clock.comp; VK_KHR_shader_clock) the span is the participants'
// earliest start to latest end, else there is no clock, so kernels for
// devices without the extension do not declare its capability.
#ifndef WBVH_TRACE_CLOCK_GLSL
#define WBVH_TRACE_CLOCK_GLSL

#include "trace/resources.glsl"

#ifdef WBVH_SHADER_CLOCK
uint clock_now() { return clockRealtime2x32EXT().x; }

// Readings relative to a per-launch base, so 32-bit values wrap safely. The
// first participant to end sets the base 2^30 ticks before its own start
// (odd, so it is never the "unset" 0): every reading of a launch shorter
// than 2^30 ticks then lies within [base, base + 2^32) and subtracts without
// ambiguity.
void clock_bracket(uint slot, uint started) {
  const uint ended = clock_now();
  const uint candidate = (started - (1u << 30u)) | 1u;
  const uint previous = atomicCompSwap(slots[slot].clock_base, 0u, candidate);
  const uint base = previous == 0u ? candidate : previous;
  atomicMax(slots[slot].clock_start_inv, ~(started - base));
  atomicMax(slots[slot].clock_end, ended - base);
}
#else
uint clock_now() { return 0u; }
void clock_bracket(uint slot, uint started) {}
#endif

shared uint workgroup_traced;  // non-zero once a subgroup of this workgroup traced in the launch

// Starts the workgroup's share of a launch; called by every invocation of
// the workgroup in uniform control flow, before its first fetch.
void launch_share_began() {
  if (subgroupElect()) atomicExchange(workgroup_traced, 0u);
  barrier();
}

// Ends a subgroup's share of launch `slot`, called as launch_share_began;
// `traced`: subgroup-uniform, whether any of its lanes took a ray;
// `started`: clock_now() before its first fetch. After the barrier every
// subgroup takes the flag with an exchange, so exactly one counts the
// workgroup, and it is clear again before any subgroup can begin the next
// launch (each exchanges before it clears).
void launch_share_ended(uint slot, bool traced, uint started) {
  if (traced && subgroupElect()) {
    atomicOr(workgroup_traced, 1u);
    atomicAdd(slots[slot].participating_subgroups, 1u);
    clock_bracket(slot, started);
  }
  barrier();
  if (subgroupElect() && atomicExchange(workgroup_traced, 0u) != 0u)
    atomicAdd(slots[slot].participating_workgroups, 1u);
}

#endif
