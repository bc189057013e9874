#include "trace/trace_bvh.h"

#include <cmath>
#include <functional>

#include "common/error.h"
#include "nodes/cwbvh.h"
#include "nodes/quantize.h"
#include "params/trace_config.h"

namespace wbvh {
namespace {

// The encoders params/variants.json names: the encoding the build made on
// the device (DeviceBuildOptions) into the nodes a traversal reads.
using Encoder = std::function<EncodedNodes(const Context&, DeviceBuildResult&)>;
const std::map<std::string, Encoder>& encoders() {
  static const std::map<std::string, Encoder> table{
      {"cwbvh", [](const Context&, DeviceBuildResult& build) {
         if (!build.cwbvh) throw Error("internal: the build encoded no CWBVH");
         DeviceCwbvh& c = *build.cwbvh;
         const CwbvhCounts counts = c.counts();
         return EncodedNodes{std::move(*c.nodes), std::move(*c.triangles),
                             c.triangle_ids->download_vector<std::uint32_t>(counts.triangle_count),
                             4 * gpu::kCwbvhNodeWords, std::uint64_t{counts.node_count} * 4 * gpu::kCwbvhNodeWords,
                             to_json(counts)};
       }}};
  return table;
}

}  // namespace

bool has_encoder(const std::string& name) { return encoders().contains(name); }

void NodeEncodings::add(const TraceConfig& config) {
  quantized = quantized || config.nodes == NodeFormat::kQuantized;
  if (const auto& encoder = find_variant("traversal", config.traversal).encoder) encoders.insert(*encoder);
}

NodeEncodings encodings_for(const TraceConfig& config) {
  NodeEncodings e;
  e.add(config);
  return e;
}

TraceBvh build_trace_bvh(const Context& context, PipelineCache& pipelines, const Mesh& mesh, const BuildConfig& config,
                         const NodeEncodings& encodings, std::uint32_t warm_builds) {
  TimedBuild timed = build_timed(context, pipelines, mesh.triangles, config, warm_builds, true, DeviceLoop::kAuto,
                                 RadixShape::kAuto, encodings.encoders.contains("cwbvh"));
  TraceBvh t{std::move(timed.result), std::move(timed.timing), {}, {}, {}, {}};
  t.wide = t.build.bvh.download();
  t.stats = compute_stats(t.wide, *t.build.binary, *t.build.collapse, config.ct, config.ci);
  if (encodings.quantized) {
    const std::vector<std::uint32_t> words = quantize_nodes(t.wide);
    t.quantized_nodes.emplace(context, words.size() * 4, "quantized nodes");
    t.quantized_nodes->upload(std::span<const std::uint32_t>(words));
  }
  for (const std::string& name : encodings.encoders) {
    const auto encoder = encoders().find(name);
    if (encoder == encoders().end()) throw Error("internal: no node encoder " + name);
    t.encoded.emplace(name, encoder->second(context, t.build));
  }
  return t;
}

const EncodedNodes* TraceBvh::encoding(const TraceConfig& config) const {
  const auto& encoder = find_variant("traversal", config.traversal).encoder;
  if (!encoder) return nullptr;
  const auto e = encoded.find(*encoder);
  if (e == encoded.end()) throw Error("internal: the " + *encoder + " nodes were not built");
  return &e->second;
}

const Buffer& TraceBvh::nodes(const TraceConfig& config) const {
  if (const EncodedNodes* e = encoding(config)) return e->nodes;
  if (config.nodes == NodeFormat::kFull) return *build.bvh.nodes;
  if (!quantized_nodes) throw Error("internal: the quantized nodes were not built");
  return *quantized_nodes;
}

const Buffer& TraceBvh::triangles(const TraceConfig& config) const {
  const EncodedNodes* e = encoding(config);
  return e ? e->triangles : *build.bvh.triangles;
}

const std::vector<std::uint32_t>& TraceBvh::triangle_ids(const TraceConfig& config) const {
  const EncodedNodes* e = encoding(config);
  return e ? e->triangle_ids : wide.triangle_ids;
}

std::uint32_t TraceBvh::node_size_bytes(const TraceConfig& config) const {
  if (const EncodedNodes* e = encoding(config)) return e->node_size_bytes;
  return 4 * (config.nodes == NodeFormat::kFull ? gpu::wide_node_words(wide.arity)
                                                : gpu::quantized_node_words(wide.arity));
}

std::uint64_t TraceBvh::node_bytes(const TraceConfig& config) const {
  if (const EncodedNodes* e = encoding(config)) return e->node_bytes;
  return nodes(config).bytes();
}

float ray_offset_for(const Mesh& mesh) {
  const gpu::Aabb& b = mesh.bounds;
  const double dx = double(b.max_x) - b.min_x, dy = double(b.max_y) - b.min_y, dz = double(b.max_z) - b.min_z;
  return static_cast<float>(kRayOffsetFraction * std::sqrt(dx * dx + dy * dy + dz * dz));
}

}  // namespace wbvh
