#pragma once
#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>

namespace wbvh {

// The period of the device-scope shader clock (VK_KHR_shader_clock), which
// Vulkan leaves unspecified, per vendor: NVIDIA's device clock counts
// nanoseconds; AMD's (s_memrealtime) runs at a fixed 100 MHz; lavapipe's
// reads os_time_get_nano (Mesa, gallivm/lp_bld_init.c maps the kernels'
// clock hook to it). Other vendors are assumed to count nanoseconds, which
// the run's ClockCheck then confirms or marks.
struct ShaderClockPeriod {
  double tick_ns = 1.0;
  std::string source;  // where tick_ns comes from
};
ShaderClockPeriod shader_clock_period(std::uint32_t vendor_id);

// Per run, the shader-clock spans of the traversal launches against the
// device timestamps around the same dispatches. The shader clock spans the
// participating invocations, the timestamps the whole dispatch, so the clock
// reads at most the timestamps, and less by the dispatch's start and stop,
// which on a CPU driver can outlast a short dispatch (its thread pool's
// wake-ups). So the run's ratio (all spans over all timestamps) must not
// exceed the band, and the best dispatch's (the one least diluted by start
// and stop) must reach it. With the single kernel the timestamps bracket the
// whole path tracer, of which the traversal launches are a part: only the
// upper bound applies. A period wrong by a factor (100 MHz read as ns, a
// cycle counter) falls outside, and the run is marked (harness:
// clock_suspect).
struct ClockCheck {
  // Bounds of clock / timestamps for a run whose clock period is right: at
  // most kUpper (the clock cannot span more than the dispatch; 5% for the
  // timestamps' own resolution); for the best separated dispatch at least
  // kLower, below the least the two agreed on lavapipe per sample (0.61: a
  // 2-vCPU VM under load, where its thread pool's wake-ups stretch short
  // dispatches by up to 4.5 ms; docs/measurement.md "One clock").
  static constexpr double kLower = 0.5, kUpper = 1.05;
  ShaderClockPeriod period;
  bool separated = true;  // else the single kernel: the upper bound alone
  double clock_ticks = 0, timestamps_ms = 0;
  double best_ratio = 0;  // the highest clock / timestamps of one dispatch
  std::uint64_t dispatches = 0;
  void record(double ticks, double dispatch_ms);
  double ratio() const;  // clock / timestamps over the run (0 before any dispatch)
  bool ok() const;
};
nlohmann::ordered_json to_json(const ClockCheck& check);

}  // namespace wbvh
