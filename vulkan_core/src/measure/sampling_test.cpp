#include "measure/sampling.h"

#include <gtest/gtest.h>

#include "common/error.h"

namespace wbvh {
namespace {

// A render of one launch (no bounces) of `ms` milliseconds and 100 rays, with image `pixel`.
RenderResult fake_render(double ms, float pixel) {
  RenderResult r;
  r.launches.push_back({100, 100, ms, std::nullopt});
  r.image = {pixel, pixel, pixel};
  return r;
}

const View kView{"v", {0, 0, 1}, {0, 0, 0}, {0, 1, 0}, 60.0f};

// The probe sizes every sample: 4 ms renders, samples of at least 10 ms: 3 renders each.
TEST(Sampling, TheProbeSizesEverySampleAndEveryRenderIsChecked) {
  int renders = 0, checks = 0;
  const RenderFunction render = [&](const View&, std::uint32_t samples) {
    EXPECT_EQ(samples, 0u);
    ++renders;
    return fake_render(4.0, 0.5f);
  };
  const RenderCheck check = [&](const RenderResult&, const RenderSummary& s, const View& view) {
    EXPECT_EQ(view.name, "v");
    EXPECT_EQ(s.issued, 100u);
    ++checks;
  };
  ViewSampler out(render, check, kView, 0, TimingSource::kTimestamps, 10);
  EXPECT_EQ(renders, 1);  // the probe only
  EXPECT_EQ(out.renders_per_sample(), 3u);
  out.sample();
  out.sample();
  EXPECT_EQ(renders, 1 + 2 * 3);
  EXPECT_EQ(checks, renders);
  ASSERT_EQ(out.samples().size(), 2u);
  for (const RenderSummary& s : out.samples()) {
    EXPECT_EQ(s.renders, 3u);
    EXPECT_EQ(s.primary.rays, 300u);
    EXPECT_DOUBLE_EQ(*s.primary.ms, 12.0);
  }
  EXPECT_TRUE(out.images_identical());
  EXPECT_EQ(out.first_image(), std::vector<float>(3, 0.5f));
}

TEST(Sampling, ADifferentImageIsNotedAndACheckStopsTheRun) {
  int renders = 0;
  const RenderFunction render = [&](const View&, std::uint32_t) { return fake_render(1.0, renders++ == 2 ? 1.0f : 0.5f); };
  const RenderCheck accept = [](const RenderResult&, const RenderSummary&, const View&) {};
  ViewSampler out(render, accept, kView, 0, TimingSource::kTimestamps, 0);
  for (int i = 0; i < 3; ++i) out.sample();
  EXPECT_EQ(renders, 1 + 3);  // min_sample_ms 0: one render per sample
  EXPECT_FALSE(out.images_identical());
  const RenderCheck refuse = [](const RenderResult&, const RenderSummary&, const View&) {
    throw Error("stack overflow", ExitCode::kCheckFailed);
  };
  EXPECT_THROW(ViewSampler(render, refuse, kView, 0, TimingSource::kTimestamps, 0), Error);  // the probe is checked
}

}  // namespace
}  // namespace wbvh
