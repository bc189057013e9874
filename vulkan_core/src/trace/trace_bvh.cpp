#include "trace/trace_bvh.h"

#include <cmath>

#include "nodes/quantize.h"
#include "common/error.h"
#include "trace/trace_config.h"

namespace wbvh {

TraceBvh build_trace_bvh(const Context& context, PipelineCache& pipelines, const Mesh& mesh, const BuildConfig& config,
                         bool quantized, std::uint32_t warm_builds) {
  TimedBuild timed = build_timed(context, pipelines, mesh.triangles, config, warm_builds, true);
  TraceBvh t{std::move(timed.result), std::move(timed.timing), {}, {}, {}};
  t.wide = t.build.bvh.download();
  t.stats = compute_stats(t.wide, *t.build.binary, *t.build.collapse, config.ct, config.ci);
  if (quantized) {
    const std::vector<std::uint32_t> words = quantize_nodes(t.wide);
    t.quantized_nodes.emplace(context, words.size() * 4, "quantized nodes");
    t.quantized_nodes->upload(std::span<const std::uint32_t>(words));
  }
  return t;
}

const Buffer& TraceBvh::nodes(NodeFormat format) const {
  if (format == NodeFormat::kFull) return *build.bvh.nodes;
  if (!quantized_nodes) throw Error("internal: the quantized nodes were not built");
  return *quantized_nodes;
}

std::uint32_t TraceBvh::node_size_bytes(NodeFormat format) const {
  return 4 * (format == NodeFormat::kFull ? gpu::wide_node_words(wide.arity) : gpu::quantized_node_words(wide.arity));
}

float ray_offset_for(const Mesh& mesh) {
  const gpu::Aabb& b = mesh.bounds;
  const double dx = double(b.max_x) - b.min_x, dy = double(b.max_y) - b.min_y, dz = double(b.max_z) - b.min_z;
  return static_cast<float>(kRayOffsetFraction * std::sqrt(dx * dx + dy * dy + dz * dz));
}

}  // namespace wbvh
