#include "trace/trace_bvh.h"

#include <cmath>

#include "common/error.h"
#include "nodes/quantize.h"
#include "trace/trace_config.h"

namespace wbvh {

TraceBvh build_trace_bvh(const Context& context, PipelineCache& pipelines, const Mesh& mesh, const BuildConfig& config,
                         NodeEncodings encodings, std::uint32_t warm_builds) {
  TimedBuild timed = build_timed(context, pipelines, mesh.triangles, config, warm_builds, true);
  TraceBvh t{std::move(timed.result), std::move(timed.timing), {}, {}, {}, {}, {}, {}};
  t.wide = t.build.bvh.download();
  t.stats = compute_stats(t.wide, *t.build.binary, *t.build.collapse, config.ct, config.ci);
  if (encodings.quantized) {
    const std::vector<std::uint32_t> words = quantize_nodes(t.wide);
    t.quantized_nodes.emplace(context, words.size() * 4, "quantized nodes");
    t.quantized_nodes->upload(std::span<const std::uint32_t>(words));
  }
  if (encodings.cwbvh) {
    t.cwbvh = encode_cwbvh(t.wide);
    t.cwbvh_nodes.emplace(context, t.cwbvh->nodes.size() * 4, "cwbvh nodes");
    t.cwbvh_nodes->upload(std::span<const std::uint32_t>(t.cwbvh->nodes));
    t.cwbvh_triangles.emplace(context, t.cwbvh->triangles.size() * sizeof(gpu::Triangle), "cwbvh triangles");
    t.cwbvh_triangles->upload(std::span<const gpu::Triangle>(t.cwbvh->triangles));
  }
  return t;
}

const Buffer& TraceBvh::nodes(const TraceConfig& config) const {
  if (config.traversal == Traversal::kCwbvh) {
    if (!cwbvh_nodes) throw Error("internal: the CWBVH was not built");
    return *cwbvh_nodes;
  }
  if (config.nodes == NodeFormat::kFull) return *build.bvh.nodes;
  if (!quantized_nodes) throw Error("internal: the quantized nodes were not built");
  return *quantized_nodes;
}

const Buffer& TraceBvh::triangles(const TraceConfig& config) const {
  if (config.traversal != Traversal::kCwbvh) return *build.bvh.triangles;
  if (!cwbvh_triangles) throw Error("internal: the CWBVH was not built");
  return *cwbvh_triangles;
}

const std::vector<std::uint32_t>& TraceBvh::triangle_ids(const TraceConfig& config) const {
  if (config.traversal != Traversal::kCwbvh) return wide.triangle_ids;
  if (!cwbvh) throw Error("internal: the CWBVH was not built");
  return cwbvh->triangle_ids;
}

std::uint32_t TraceBvh::node_size_bytes(const TraceConfig& config) const {
  if (config.traversal == Traversal::kCwbvh) return 4 * gpu::kCwbvhNodeWords;
  return 4 * (config.nodes == NodeFormat::kFull ? gpu::wide_node_words(wide.arity)
                                                : gpu::quantized_node_words(wide.arity));
}

float ray_offset_for(const Mesh& mesh) {
  const gpu::Aabb& b = mesh.bounds;
  const double dx = double(b.max_x) - b.min_x, dy = double(b.max_y) - b.min_y, dz = double(b.max_z) - b.min_z;
  return static_cast<float>(kRayOffsetFraction * std::sqrt(dx * dx + dy * dy + dz * dz));
}

}  // namespace wbvh
