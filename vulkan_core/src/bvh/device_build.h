#pragma once
#include <cstdint>
#include <map>
#include <optional>
#include <span>
#include <string>

#include "bvh/bvh.h"
#include "bvh/config.h"
#include "device/buffer.h"
#include "device/context.h"
#include "device/pipeline.h"

namespace wbvh {

// The BVH built on the device (bvh/README.md), left in device buffers for
// traversal, with per-stage device times.
struct DeviceBvh {
  std::uint32_t arity = 0;
  std::uint32_t node_count = 0;
  std::uint32_t triangle_count = 0;
  std::optional<Buffer> nodes;         // node_count wide nodes (layout.h)
  std::optional<Buffer> triangles;     // reordered
  std::optional<Buffer> triangle_ids;  // original index of each reordered triangle

  WideBvh download() const;
};

struct DeviceBuildResult {
  DeviceBvh bvh;
  std::uint32_t ploc_iterations = 0;
  std::uint32_t widen_levels = 0;
  std::map<std::string, double> stage_ms;  // bounds, morton, sort, ploc|lbvh, collapse, widen; "total"
  // Intermediate results, downloaded only when asked (tests compare them
  // with the CPU reference stage by stage).
  std::optional<MortonResult> morton;
  std::optional<SortResult> sort;
  std::optional<BinaryBvh> binary;
  std::optional<CollapseResult> collapse;
};

struct DeviceBuildOptions {
  bool keep_intermediates = false;
};

// Builds the BVH of `triangles` on the device of `context`.
DeviceBuildResult build_on_device(const Context& context, PipelineCache& pipelines,
                                  std::span<const gpu::Triangle> triangles, const BuildConfig& config,
                                  const DeviceBuildOptions& options = {});

}  // namespace wbvh
