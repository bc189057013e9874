#include "measure/ray_timing.h"

#include <algorithm>
#include <cmath>

#include "common/statistics.h"

namespace wbvh {

std::string describe(TimingSource source) {
  switch (source) {
    case TimingSource::kTimestamps:
      return "device timestamps around each traversal dispatch (the device has no shader clock)";
    case TimingSource::kShaderClock:
      return "shader clock (device scope, ns): first invocation's start to last invocation's end of each "
             "traversal stage, both kernel modes (separated kernels: device timestamps beside it)";
    case TimingSource::kHostWall:
      return "host wall time of the Embree intersect calls";
  }
  return "unknown";
}

std::string to_string(TimingSource source) {
  switch (source) {
    case TimingSource::kTimestamps:
      return "timestamps";
    case TimingSource::kShaderClock:
      return "shader_clock";
    case TimingSource::kHostWall:
      return "host_wall";
  }
  return "unknown";
}

std::uint32_t effective_min_sample_ms(const Context& context, std::uint32_t requested) {
  if (requested != 0) return requested;
  return context.properties().deviceType == VK_PHYSICAL_DEVICE_TYPE_CPU ? kCpuMinSampleMs : kGpuMinSampleMs;
}

std::uint32_t renders_per_sample(const RenderSummary& probe, std::uint32_t min_sample_ms) {
  const double ms = probe.traversal_ms();
  if (!(ms > 0)) return 1;
  return static_cast<std::uint32_t>(std::clamp(std::ceil(min_sample_ms / ms), 1.0, 1e6));
}

RenderSummary summarize(const RenderResult& render, std::uint32_t bounces, TimingSource source) {
  RenderSummary s;
  s.renders = 1;
  s.total_ms = render.total_ms;
  for (std::size_t slot = 0; slot < render.launches.size(); ++slot) {
    const LaunchResult& l = render.launches[slot];
    RayKind& kind = slot % (bounces + 1) == 0 ? s.primary : s.secondary;
    kind.rays += l.rays;
    const std::optional<double> ms = source == TimingSource::kShaderClock ? l.clock_ms : std::optional<double>(l.ms);
    if (ms) kind.ms = kind.ms.value_or(0.0) + *ms;
    if (source == TimingSource::kShaderClock && l.ms > 0) kind.timestamp_ms = kind.timestamp_ms.value_or(0.0) + l.ms;
    kind.nodes_visited += l.nodes_visited;
    kind.boxes_tested += l.boxes_tested;
    kind.triangles_tested += l.triangles_tested;
    s.issued += l.rays;
    s.finished += l.finished;
  }
  return s;
}

namespace {

void add(std::optional<double>& into, const std::optional<double>& value) {
  if (value) into = into.value_or(0.0) + *value;
}

void add(RayKind& into, const RayKind& kind) {
  into.rays += kind.rays;
  add(into.ms, kind.ms);
  add(into.timestamp_ms, kind.timestamp_ms);
  into.nodes_visited += kind.nodes_visited;
  into.boxes_tested += kind.boxes_tested;
  into.triangles_tested += kind.triangles_tested;
}

}  // namespace

void accumulate(RenderSummary& sample, const RenderSummary& render) {
  add(sample.primary, render.primary);
  add(sample.secondary, render.secondary);
  sample.renders += render.renders;
  sample.total_ms += render.total_ms;
  sample.issued += render.issued;
  sample.finished += render.finished;
}

nlohmann::ordered_json mrays_per_second(std::uint64_t rays, std::optional<double> ms) {
  if (!ms || *ms <= 0) return nullptr;
  return static_cast<double>(rays) / (*ms * 1e3);
}

namespace {

nlohmann::ordered_json kind_json(const std::vector<RenderSummary>& reps, bool primary) {
  nlohmann::ordered_json ms = nlohmann::ordered_json::array(), mrps = nlohmann::ordered_json::array();
  for (const RenderSummary& r : reps) {
    const RayKind& k = primary ? r.primary : r.secondary;
    ms.push_back(k.ms ? nlohmann::ordered_json(*k.ms) : nullptr);
    mrps.push_back(mrays_per_second(k.rays, k.ms));
  }
  const RayKind& first = primary ? reps.front().primary : reps.front().secondary;
  return {{"rays", first.rays}, {"ms", ms}, {"mrps", mrps}};
}

}  // namespace

nlohmann::ordered_json view_json(const std::string& view, const std::vector<RenderSummary>& reps) {
  nlohmann::ordered_json j{{"view", view},
                           {"renders_per_sample", reps.front().renders},
                           {"primary", kind_json(reps, true)},
                           {"secondary", kind_json(reps, false)}};
  if (reps.front().primary.timestamp_ms) {
    nlohmann::ordered_json p = nlohmann::ordered_json::array(), s = nlohmann::ordered_json::array();
    for (const RenderSummary& r : reps) {
      p.push_back(r.primary.timestamp_ms.value_or(0.0));
      s.push_back(r.secondary.timestamp_ms.value_or(0.0));
    }
    j["timestamps_ms"] = {{"primary", p}, {"secondary", s}};
  }
  nlohmann::ordered_json total = nlohmann::ordered_json::array();
  for (const RenderSummary& r : reps) total.push_back(r.total_ms);
  j["total_ms"] = total;
  return j;
}

nlohmann::ordered_json aggregate_json(const std::vector<std::vector<RenderSummary>>& views, bool primary) {
  const std::size_t repeats = views.front().size();
  std::uint64_t rays = 0;
  std::vector<double> samples;
  nlohmann::ordered_json per_repeat = nlohmann::ordered_json::array();
  for (std::size_t r = 0; r < repeats; ++r) {
    std::uint64_t rep_rays = 0;
    double ms = 0;
    bool timed = true;
    for (const auto& view : views) {
      const RayKind& k = primary ? view[r].primary : view[r].secondary;
      rep_rays += k.rays;
      if (k.ms) ms += *k.ms;
      else timed = false;
    }
    if (r == 0) rays = rep_rays;
    if (timed && ms > 0) {
      samples.push_back(static_cast<double>(rep_rays) / (ms * 1e3));
      per_repeat.push_back(samples.back());
    } else {
      per_repeat.push_back(nullptr);
    }
  }
  return {{"rays", rays},
          {"mrps", samples.size() == repeats ? nlohmann::ordered_json(median(samples)) : nullptr},
          {"mrps_per_repeat", per_repeat}};
}

nlohmann::ordered_json counters_json(const std::vector<std::vector<RenderSummary>>& views) {
  auto kind = [&](bool primary) {
    std::uint64_t rays = 0, nodes = 0, boxes = 0, triangles = 0;
    for (const auto& view : views) {
      const RayKind& k = primary ? view.front().primary : view.front().secondary;
      rays += k.rays;
      nodes += k.nodes_visited;
      boxes += k.boxes_tested;
      triangles += k.triangles_tested;
    }
    return nlohmann::ordered_json{{"rays", rays},
                                  {"nodes_visited", nodes},
                                  {"boxes_tested", boxes},
                                  {"triangles_tested", triangles}};
  };
  return {{"primary", kind(true)}, {"secondary", kind(false)}};
}

}  // namespace wbvh
