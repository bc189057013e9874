#include "measure/sampling.h"

#include <utility>

namespace wbvh {

ViewSampler::ViewSampler(RenderFunction render, RenderCheck check, View view, std::uint32_t bounces,
                         TimingSource timing, std::uint32_t min_sample_ms, std::optional<std::uint32_t> renders)
    : render_(std::move(render)), check_(std::move(check)), view_(std::move(view)), bounces_(bounces),
      timing_(timing) {
  // A sample renders the view as often as it takes to last min_sample_ms,
  // judged by one untimed render of it; every sample renders it as often.
  const RenderResult probe = render_(view_, 0);
  const RenderSummary probed = summarize(probe, bounces_, timing_);
  check_(probe, probed, view_);
  renders_ = renders ? *renders : wbvh::renders_per_sample(probed, min_sample_ms);
}

RenderSummary ViewSampler::sample() {
  RenderSummary sample;
  for (std::uint32_t i = 0; i < renders_; ++i) {
    RenderResult result = render_(view_, 0);
    const RenderSummary one = summarize(result, bounces_, timing_);
    check_(result, one, view_);
    accumulate(sample, one);
    if (first_image_.empty()) first_image_ = std::move(result.image);
    else images_identical_ = images_identical_ && result.image == first_image_;
  }
  samples_.push_back(sample);
  return sample;
}

}  // namespace wbvh
