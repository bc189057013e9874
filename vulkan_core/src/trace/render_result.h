#pragma once
#include <cstdint>
#include <optional>
#include <vector>

#include "common/layout.h"

namespace wbvh {

// What one traversal launch (one sample, one bounce) of a view did.
struct LaunchResult {
  std::uint32_t rays = 0;      // issued by generate / shade
  std::uint32_t finished = 0;  // closest hits written by the traversal
  double ms = 0;  // device timestamps around the traversal dispatch (separated; 0 in the single kernel) or Embree's wall time
  std::optional<double> clock_ms;  // shader clock: first start to last end of the launch's traversal
  std::uint64_t nodes_visited = 0, boxes_tested = 0, triangles_tested = 0;  // with counters
};

// One rendered view.
struct RenderResult {
  std::vector<float> image;            // RGB radiance averaged over samples, row 0 at the top
  std::vector<LaunchResult> launches;  // index sample * (bounces + 1) + bounce
  double total_ms = 0;                 // device time of all the view's dispatches
  std::uint32_t stack_overflows = 0;   // rays that ran out of traversal stack
  // With TraceConfig::record: every launch's rays and hits, launch by launch.
  std::vector<std::vector<gpu::Ray>> rays;
  std::vector<std::vector<gpu::Hit>> hits;
};

}  // namespace wbvh
