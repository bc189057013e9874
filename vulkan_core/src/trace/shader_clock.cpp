#include "trace/shader_clock.h"

#include <algorithm>

namespace wbvh {
namespace {
constexpr std::uint32_t kVendorNvidia = 0x10DE, kVendorAmd = 0x1002, kVendorMesa = 0x10005;  // VK_VENDOR_ID_MESA
}  // namespace

ShaderClockPeriod shader_clock_period(std::uint32_t vendor_id) {
  switch (vendor_id) {
    case kVendorNvidia: return {1.0, "vendor: NVIDIA's device clock counts nanoseconds"};
    case kVendorAmd: return {10.0, "vendor: AMD's realtime counter runs at 100 MHz"};
    case kVendorMesa: return {1.0, "vendor: Mesa's CPU drivers read os_time_get_nano"};
    default: return {1.0, "assumed nanoseconds (vendor not known); checked against the timestamps"};
  }
}

void ClockCheck::record(double ticks, double dispatch_ms) {
  clock_ticks += ticks;
  timestamps_ms += dispatch_ms;
  if (dispatch_ms > 0) best_ratio = std::max(best_ratio, ticks * period.tick_ns * 1e-6 / dispatch_ms);
  ++dispatches;
}

double ClockCheck::ratio() const {
  return timestamps_ms > 0 ? clock_ticks * period.tick_ns * 1e-6 / timestamps_ms : 0.0;
}

bool ClockCheck::ok() const {
  return dispatches > 0 && ratio() <= kUpper && (!separated || (best_ratio >= kLower && best_ratio <= kUpper));
}

nlohmann::ordered_json to_json(const ClockCheck& check) {
  return {{"ratio", check.ratio()},
          {"best_ratio", check.best_ratio},
          {"band", {check.separated ? ClockCheck::kLower : 0.0, ClockCheck::kUpper}},
          {"ok", check.ok()},
          {"tick_ns", check.period.tick_ns},
          {"source", check.period.source},
          // The period that would make the clock span the timestamps exactly
          // (an upper bound on the true one: the dispatches' start and stop are inside).
          {"calibrated_tick_ns", check.clock_ticks > 0 ? check.timestamps_ms * 1e6 / check.clock_ticks : 0.0},
          {"compared", check.separated ? "traversal dispatches" : "whole single-kernel dispatches"},
          {"dispatches", check.dispatches}};
}

}  // namespace wbvh
