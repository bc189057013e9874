#include "measure/sampling.h"

#include <utility>

namespace wbvh {

ViewSamples sample_view(const RenderFunction& render, const RenderCheck& check, const View& view,
                        std::uint32_t repeat, std::uint32_t bounces, TimingSource timing, std::uint32_t min_sample_ms) {
  // A sample renders the view as often as it takes to last min_sample_ms,
  // judged by one untimed render of it; every sample renders it as often.
  const RenderResult probe = render(view, 0);
  const RenderSummary probed = summarize(probe, bounces, timing);
  check(probe, probed, view);
  const std::uint32_t renders = renders_per_sample(probed, min_sample_ms);
  ViewSamples out;
  for (std::uint32_t r = 0; r < repeat; ++r) {
    RenderSummary& sample = out.samples.emplace_back();
    for (std::uint32_t i = 0; i < renders; ++i) {
      RenderResult result = render(view, 0);
      const RenderSummary one = summarize(result, bounces, timing);
      check(result, one, view);
      accumulate(sample, one);
      if (out.first_image.empty()) out.first_image = std::move(result.image);
      else out.images_identical = out.images_identical && result.image == out.first_image;
    }
  }
  return out;
}

}  // namespace wbvh
