#pragma once
#include <cstdint>
#include <span>

#include "common/layout.h"
#include "scene/views.h"
#include "trace/embree_scene.h"
#include "trace/render_result.h"
#include "params/trace_config.h"

namespace wbvh {

// The path tracer of shaders/trace/path.glsl on the host, every ray traced
// by Embree: the same camera, random numbers, shading and bounces, so the
// rays (and their count) match the GPU's up to rounding. Each launch's ms is
// the wall time of its Embree calls alone.
class EmbreeTracer {
 public:
  EmbreeTracer(const EmbreeScene& scene, std::span<const gpu::Triangle> triangles, float ray_offset,
               const TraceConfig& config);
  RenderResult render(const View& view, std::uint32_t samples = 0) const;

 private:
  const EmbreeScene& scene_;
  std::span<const gpu::Triangle> triangles_;
  float ray_offset_;
  TraceConfig config_;
};

}  // namespace wbvh
