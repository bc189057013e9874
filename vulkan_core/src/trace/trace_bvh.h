#pragma once
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "bvh/bvh.h"
#include "params/build_config.h"
#include "bvh/device_build.h"
#include "bvh/stats.h"
#include "device/buffer.h"
#include "device/context.h"
#include "device/pipeline.h"
#include "scene/mesh.h"
#include "params/trace_config.h"

namespace wbvh {

// Nodes a traversal variant reads in place of the build's own, encoded on the
// device by its encoder (params/variants.json "encoder") as a stage of the
// build, with the triangles in the order its hits index.
struct EncodedNodes {
  Buffer nodes, triangles;
  std::vector<std::uint32_t> triangle_ids;  // the original index of each of `triangles`
  std::uint32_t node_size_bytes = 0;
  std::uint64_t node_bytes = 0;  // of its nodes (the buffer may have room for more)
  nlohmann::ordered_json json;  // its statistics and encode time: the build JSON's build.ENCODER
};

// The BVH a trace runs on, built on the device and left in its buffers; the
// downloaded copy gives the statistics, maps triangle ids for verify and is
// encoded into the quantized nodes or a variant's encoding when a trace reads those.
struct TraceBvh {
  DeviceBuildResult build;  // stage_ms: medians of the warm builds
  BuildTiming timing;
  WideBvh wide;
  BvhStats stats;
  std::optional<Buffer> quantized_nodes;
  std::map<std::string, EncodedNodes> encoded;  // by encoder name

  // What the traversal of `config` reads: nodes, triangles (in the order
  // its hits index), the original index of each of those triangles.
  const Buffer& nodes(const TraceConfig& config) const;
  const Buffer& triangles(const TraceConfig& config) const;
  const std::vector<std::uint32_t>& triangle_ids(const TraceConfig& config) const;
  std::uint32_t node_size_bytes(const TraceConfig& config) const;
  std::uint64_t node_bytes(const TraceConfig& config) const;  // of the nodes it reads

 private:
  const EncodedNodes* encoding(const TraceConfig& config) const;  // null: the build's nodes
};

// The node encodings traces need beside the build's own nodes.
struct NodeEncodings {
  bool quantized = false;
  std::set<std::string> encoders;  // of params/variants.json
  void add(const TraceConfig& config);  // what the traversal of `config` reads
};
NodeEncodings encodings_for(const TraceConfig& config);
// Whether trace_bvh.cpp has the encoder `name` (every variant's must exist).
bool has_encoder(const std::string& name);

// Builds on the device, timed as build_timed with `warm_builds` (0: the
// one cold build), with the variants' encodings `encodings` asks for as
// stages of the build; the quantized nodes are encoded on the host from
// the downloaded nodes and uploaded, outside the build's times.
TraceBvh build_trace_bvh(const Context& context, PipelineCache& pipelines, const Mesh& mesh, const BuildConfig& config,
                         const NodeEncodings& encodings, std::uint32_t warm_builds = 0);

// How far secondary rays start off the surface for this scene.
float ray_offset_for(const Mesh& mesh);

}  // namespace wbvh
