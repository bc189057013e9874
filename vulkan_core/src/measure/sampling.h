#pragma once
#include <cstdint>
#include <functional>
#include <optional>
#include <vector>

#include "measure/ray_timing.h"
#include "scene/views.h"
#include "trace/render_result.h"

namespace wbvh {

// Renders a view with `samples` samples per pixel (0: the config's spp), by any tracer.
using RenderFunction = std::function<RenderResult(const View& view, std::uint32_t samples)>;
// Checks one render and its summary; throws wbvh::Error to stop the run.
using RenderCheck = std::function<void(const RenderResult&, const RenderSummary&, const View&)>;

// The timed samples of one view (docs/measurement.md): on construction one
// untimed render judges how many renders make a sample last `min_sample_ms`
// (unless `renders` fixes it: the same run prepared in several processes
// renders alike); each sample() then renders the view that many times, every
// render checked. Samples of several views (and of several runs) may interleave.
class ViewSampler {
 public:
  ViewSampler(RenderFunction render, RenderCheck check, View view, std::uint32_t bounces, TimingSource timing,
              std::uint32_t min_sample_ms, std::optional<std::uint32_t> renders = std::nullopt);
  RenderSummary sample();

  const View& view() const { return view_; }
  std::uint32_t renders_per_sample() const { return renders_; }
  const std::vector<RenderSummary>& samples() const { return samples_; }
  const std::vector<float>& first_image() const { return first_image_; }  // of the first timed render
  bool images_identical() const { return images_identical_; }  // every timed render's image was the first's

 private:
  RenderFunction render_;
  RenderCheck check_;
  View view_;
  std::uint32_t bounces_;
  TimingSource timing_;
  std::uint32_t renders_ = 1;
  std::vector<RenderSummary> samples_;
  std::vector<float> first_image_;
  bool images_identical_ = true;
};

}  // namespace wbvh
