#pragma once
#include <cstdint>
#include <functional>
#include <vector>

#include "measure/ray_timing.h"
#include "scene/views.h"
#include "trace/render_result.h"

namespace wbvh {

// Renders a view with `samples` samples per pixel (0: the config's spp), by any tracer.
using RenderFunction = std::function<RenderResult(const View& view, std::uint32_t samples)>;
// Checks one render and its summary; throws wbvh::Error to stop the run.
using RenderCheck = std::function<void(const RenderResult&, const RenderSummary&, const View&)>;

// The timed samples of one view (docs/measurement.md): one untimed render
// judges how many renders make a sample last `min_sample_ms`; then `repeat`
// samples of that many renders each, every render checked.
struct ViewSamples {
  std::vector<RenderSummary> samples;
  std::vector<float> first_image;  // of the first timed render
  bool images_identical = true;    // every timed render's image was the first's, bit for bit
};
ViewSamples sample_view(const RenderFunction& render, const RenderCheck& check, const View& view,
                        std::uint32_t repeat, std::uint32_t bounces, TimingSource timing, std::uint32_t min_sample_ms);

}  // namespace wbvh
