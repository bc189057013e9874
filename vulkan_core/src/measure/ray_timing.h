#pragma once
#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "device/context.h"
#include "trace/render_result.h"

namespace wbvh {

// Which measurement gives the primary/secondary split of a render.
enum class TimingSource {
  kTimestamps,   // device timestamps around each traversal dispatch (separated kernels)
  kShaderClock,  // shader clock, first invocation start to last invocation end of each traversal stage
  kHostWall,     // wall time of the Embree calls
};
std::string describe(TimingSource source);
std::string to_string(TimingSource source);  // shader_clock, timestamps, host_wall

// Rays of one kind (primary = bounce 0, secondary = the rest) in one render
// or one sample (several renders of a view).
struct RayKind {
  std::uint64_t rays = 0;
  std::optional<double> ms;            // by the run's clock (TimingSource); empty if it has none
  std::optional<double> timestamp_ms;  // device timestamps beside the shader clock (separated kernels)
  std::uint64_t nodes_visited = 0, boxes_tested = 0, triangles_tested = 0;
};

struct RenderSummary {
  RayKind primary, secondary;
  std::uint32_t renders = 0;
  double total_ms = 0;
  std::uint64_t issued = 0, finished = 0;

  double traversal_ms() const { return primary.ms.value_or(0.0) + secondary.ms.value_or(0.0); }
};

RenderSummary summarize(const RenderResult& render, std::uint32_t bounces, TimingSource source);
// Adds one render (or sample) to a sample.
void accumulate(RenderSummary& sample, const RenderSummary& render);

// The shortest timed sample by device type when the run does not choose
// (docs/measurement.md measures why).
inline constexpr std::uint32_t kCpuMinSampleMs = 200, kGpuMinSampleMs = 20;
std::uint32_t effective_min_sample_ms(const Context& context, std::uint32_t requested);

// How often a sample renders a view so that it lasts at least
// `min_sample_ms`, from one render of it (`probe`), judged by the run's clock.
std::uint32_t renders_per_sample(const RenderSummary& probe, std::uint32_t min_sample_ms);

// MRays/s, or null when there is no time.
nlohmann::ordered_json mrays_per_second(std::uint64_t rays, std::optional<double> ms);

// The "views" entry of one view over its samples:
// {view, renders_per_sample, primary: {rays, ms: [...], mrps: [...]}, secondary: {...},
//  timestamps_ms: {primary: [...], secondary: [...]} (beside the shader clock), total_ms: [...]}.
nlohmann::ordered_json view_json(const std::string& view, const std::vector<RenderSummary>& repetitions);

// Totals over views per repetition and their median:
// {rays, mrps (median), mrps_per_repeat: [...]}, for one kind.
nlohmann::ordered_json aggregate_json(const std::vector<std::vector<RenderSummary>>& views, bool primary);

// Exact event counts of one repetition (the first) summed over views.
nlohmann::ordered_json counters_json(const std::vector<std::vector<RenderSummary>>& views);

}  // namespace wbvh
