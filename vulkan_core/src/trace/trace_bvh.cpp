#include "trace/trace_bvh.h"

#include <cmath>
#include <functional>

#include "common/error.h"
#include "nodes/cwbvh.h"
#include "nodes/quantize.h"
#include "params/trace_config.h"

namespace wbvh {
namespace {

// A variant's node encoding on the host: node words, triangles in the order
// the hits index, their original indices, node size, statistics.
struct HostEncoding {
  std::vector<std::uint32_t> nodes;
  std::vector<gpu::Triangle> triangles;
  std::vector<std::uint32_t> triangle_ids;
  std::uint32_t node_size_bytes = 0;
  nlohmann::ordered_json json;
};

// The encoders params/variants.json names (nodes/).
const std::map<std::string, std::function<HostEncoding(const WideBvh&)>>& encoders() {
  static const std::map<std::string, std::function<HostEncoding(const WideBvh&)>> table{
      {"cwbvh", [](const WideBvh& wide) {
         Cwbvh c = encode_cwbvh(wide);
         nlohmann::ordered_json json = to_json(c);
         return HostEncoding{std::move(c.nodes), std::move(c.triangles), std::move(c.triangle_ids),
                             4 * gpu::kCwbvhNodeWords, std::move(json)};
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
  TimedBuild timed = build_timed(context, pipelines, mesh.triangles, config, warm_builds, true);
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
    HostEncoding h = encoder->second(t.wide);
    EncodedNodes e{Buffer(context, h.nodes.size() * 4, name + " nodes"),
                   Buffer(context, h.triangles.size() * sizeof(gpu::Triangle), name + " triangles"),
                   std::move(h.triangle_ids), h.node_size_bytes, std::move(h.json)};
    e.nodes.upload(std::span<const std::uint32_t>(h.nodes));
    e.triangles.upload(std::span<const gpu::Triangle>(h.triangles));
    t.encoded.emplace(name, std::move(e));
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

float ray_offset_for(const Mesh& mesh) {
  const gpu::Aabb& b = mesh.bounds;
  const double dx = double(b.max_x) - b.min_x, dy = double(b.max_y) - b.min_y, dz = double(b.max_z) - b.min_z;
  return static_cast<float>(kRayOffsetFraction * std::sqrt(dx * dx + dy * dy + dz * dz));
}

}  // namespace wbvh
