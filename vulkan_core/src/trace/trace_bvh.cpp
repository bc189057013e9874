#include "trace/trace_bvh.h"

#include <cmath>

#include "trace/trace_config.h"

namespace wbvh {

TraceBvh build_trace_bvh(const Context& context, PipelineCache& pipelines, const Mesh& mesh,
                         const BuildConfig& config) {
  TraceBvh t{build_on_device(context, pipelines, mesh.triangles, config, {.keep_intermediates = true}), {}, {}};
  t.wide = t.build.bvh.download();
  t.stats = compute_stats(t.wide, *t.build.binary, *t.build.collapse, config.ct, config.ci);
  return t;
}

float ray_offset_for(const Mesh& mesh) {
  const gpu::Aabb& b = mesh.bounds;
  const double dx = double(b.max_x) - b.min_x, dy = double(b.max_y) - b.min_y, dz = double(b.max_z) - b.min_z;
  return static_cast<float>(kRayOffsetFraction * std::sqrt(dx * dx + dy * dy + dz * dz));
}

}  // namespace wbvh
