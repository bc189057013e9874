#pragma once
#include <optional>

#include "bvh/bvh.h"
#include "bvh/config.h"
#include "bvh/device_build.h"
#include "bvh/stats.h"
#include "device/buffer.h"
#include "device/context.h"
#include "device/pipeline.h"
#include "nodes/cwbvh.h"
#include "scene/mesh.h"
#include "trace/trace_config.h"

namespace wbvh {

// The BVH a trace runs on, built on the device and left in its buffers; the
// downloaded copy gives the statistics, maps triangle ids for verify and is
// encoded into the quantized nodes or the CWBVH when a trace reads those.
struct TraceBvh {
  DeviceBuildResult build;  // stage_ms: medians of the warm builds
  BuildTiming timing;
  WideBvh wide;
  BvhStats stats;
  std::optional<Buffer> quantized_nodes;
  std::optional<Cwbvh> cwbvh;  // with its own triangle order
  std::optional<Buffer> cwbvh_nodes, cwbvh_triangles;

  // What the traversal of `config` reads: nodes, triangles (in the order
  // its hits index), the original index of each of those triangles.
  const Buffer& nodes(const TraceConfig& config) const;
  const Buffer& triangles(const TraceConfig& config) const;
  const std::vector<std::uint32_t>& triangle_ids(const TraceConfig& config) const;
  std::uint32_t node_size_bytes(const TraceConfig& config) const;
};

// The node encodings a trace needs beside the build's own nodes.
struct NodeEncodings {
  bool quantized = false;
  bool cwbvh = false;
};

// Builds on the device, timed as build_timed with `warm_builds` (0: the
// one cold build); then encodes and uploads the nodes `encodings` asks for
// (on the host: passes over the downloaded nodes, outside the build's times).
TraceBvh build_trace_bvh(const Context& context, PipelineCache& pipelines, const Mesh& mesh, const BuildConfig& config,
                         NodeEncodings encodings, std::uint32_t warm_builds = 0);

// How far secondary rays start off the surface for this scene.
float ray_offset_for(const Mesh& mesh);

}  // namespace wbvh
