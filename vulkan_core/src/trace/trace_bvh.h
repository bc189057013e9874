#pragma once
#include <optional>

#include "bvh/bvh.h"
#include "bvh/config.h"
#include "bvh/device_build.h"
#include "bvh/stats.h"
#include "device/buffer.h"
#include "device/context.h"
#include "device/pipeline.h"
#include "scene/mesh.h"
#include "trace/trace_config.h"

namespace wbvh {

// The BVH a trace runs on, built on the device and left in its buffers; the
// downloaded copy gives the statistics, maps triangle ids for verify and is
// encoded into the quantized nodes when a trace reads those.
struct TraceBvh {
  DeviceBuildResult build;  // stage_ms: medians of the warm builds
  BuildTiming timing;
  WideBvh wide;
  BvhStats stats;
  std::optional<Buffer> quantized_nodes;

  // The node buffer the traversal reads for `format`.
  const Buffer& nodes(NodeFormat format) const;
  std::uint32_t node_size_bytes(NodeFormat format) const;
};

// Builds on the device, timed as build_timed with `warm_builds` (0: the
// one cold build); with `quantized`, also encodes and uploads the quantized
// nodes (on the host: a pass over the downloaded nodes).
TraceBvh build_trace_bvh(const Context& context, PipelineCache& pipelines, const Mesh& mesh, const BuildConfig& config,
                         bool quantized, std::uint32_t warm_builds = 0);

// How far secondary rays start off the surface for this scene.
float ray_offset_for(const Mesh& mesh);

}  // namespace wbvh
