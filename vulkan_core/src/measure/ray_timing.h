#pragma once
#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "trace/render_result.h"

namespace wbvh {

// Which measurement gives the primary/secondary split of a render.
enum class TimingSource {
  kTimestamps,   // device timestamps around each traversal dispatch (separated kernels)
  kShaderClock,  // shader clock, first invocation start to last invocation end of each traversal stage
  kHostWall,     // wall time of the Embree calls
};
std::string describe(TimingSource source);

// Rays of one kind (primary = bounce 0, secondary = the rest) in one render.
struct RayKind {
  std::uint64_t rays = 0;
  std::optional<double> ms;        // from the render's timing source; empty if it has none
  std::optional<double> clock_ms;  // shader clock, when the device has one
  std::uint64_t nodes_visited = 0, boxes_tested = 0, triangles_tested = 0;
};

struct RenderSummary {
  RayKind primary, secondary;
  double total_ms = 0;
  std::uint64_t issued = 0, finished = 0;
};

RenderSummary summarize(const RenderResult& render, std::uint32_t bounces, TimingSource source);

// MRays/s, or null when there is no time.
nlohmann::ordered_json mrays_per_second(std::uint64_t rays, std::optional<double> ms);

// The "views" entry of one view over its repetitions:
// {view, primary: {rays, ms: [...], mrps: [...]}, secondary: {...},
//  clock_ms: {primary: [...], secondary: [...]} (with a clock), total_ms: [...]}.
nlohmann::ordered_json view_json(const std::string& view, const std::vector<RenderSummary>& repetitions);

// Totals over views per repetition and their median:
// {rays, mrps (median), mrps_per_repeat: [...]}, for one kind.
nlohmann::ordered_json aggregate_json(const std::vector<std::vector<RenderSummary>>& views, bool primary);

// Exact event counts of one repetition (the first) summed over views.
nlohmann::ordered_json counters_json(const std::vector<std::vector<RenderSummary>>& views);

}  // namespace wbvh
