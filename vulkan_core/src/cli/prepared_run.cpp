#include "cli/prepared_run.h"

#include <filesystem>
#include <thread>

#include "cli/json_blocks.h"
#include "common/error.h"
#include "device/info.h"
#include "measure/pipeline_stats.h"
#include "measure/ray_timing.h"
#include "scene/ply.h"
#include "trace/embree_tracer.h"
#include "trace/gpu_tracer.h"
#include "trace/image.h"

namespace wbvh::cli {
namespace {

// Where the image of `view` goes: --image-dir/VIEW.pfm, --image as given
// for a single view, else --image with the view name before the extension.
std::optional<std::filesystem::path> image_path(const RunInputs& o, const View& view, std::size_t view_count) {
  if (!o.image_dir.empty()) return std::filesystem::path(o.image_dir) / (view.name + ".pfm");
  if (o.image.empty()) return std::nullopt;
  std::filesystem::path p(o.image);
  if (view_count == 1) return p;
  return p.parent_path() / (p.stem().string() + "." + view.name + p.extension().string());
}

// Stops the run at the first render that lost rays or overflowed a stack.
void check_render(const RenderResult& render, const RenderSummary& summary, const View& view, const TraceConfig& c) {
  if (render.stack_overflows > 0)
    throw Error("traversal stack overflow: " + std::to_string(render.stack_overflows) + " rays of view '" +
                    view.name + "' needed more than --stack-size " + std::to_string(effective_stack_size(c)) +
                    " entries, so their hits may be wrong",
                ExitCode::kCheckFailed);
  if (summary.issued != summary.finished)
    throw Error("view '" + view.name + "': " + std::to_string(summary.issued) + " rays issued but " +
                    std::to_string(summary.finished) + " finished",
                ExitCode::kCheckFailed);
}

nlohmann::ordered_json intersection_json() {
  return {{"box", "slab test with finite reciprocal directions (no 0*inf NaN) and the exit distance scaled by "
                  "1+2*gamma(3) (Ize 2013), ray range [tmin, closest hit]"},
          {"triangle", "watertight"},
          {"triangle_distance", "plane through the stable (least-cancelling) normal, as Embree's robust mode"}};
}

// The build block of --backend ray_query: the driver's structures, their
// memory, and the build timed as ours.
nlohmann::ordered_json ray_query_build_json(const TimedRayQueryBuild& built) {
  const RayQueryMemory& m = built.scene->memory();
  nlohmann::ordered_json build;
  build["structure"] = {{"blas", "one opaque triangle geometry, PREFER_FAST_TRACE | ALLOW_COMPACTION, compacted"},
                        {"tlas", "one identity instance"}};
  build["times_ms"] = built.stage_ms;
  build["memory"] = {{"blas_bytes", m.blas_bytes},
                     {"blas_compacted_bytes", m.blas_compacted_bytes},
                     {"tlas_bytes", m.tlas_bytes},
                     {"scratch_bytes", m.scratch_bytes},
                     {"vertex_bytes", m.vertex_bytes}};
  add_build_timing_json(build, built.stage_ms, built.timing);
  return build;
}

// What makes two runs' BVHs the same: the scene, every build parameter, the
// warm builds and the node encodings their traversals read.
std::string build_key(const std::string& scene, const RunParameters& parameters) {
  std::string key = scene + "|" + parameters.backend + "|warm " + std::to_string(parameters.build_repeat);
  for (const Parameter& p : parameter_table())
    if (p.stage == ParameterStage::kBuild && applies_to(p, parameters.backend))
      key += "|" + p.name + " " + parameter_text(p, p.get(parameters));
  const NodeEncodings encodings = encodings_for(parameters.trace);
  key += encodings.quantized ? "|quantized" : "";
  for (const std::string& encoder : encodings.encoders) key += "|" + encoder;
  return key;
}

}  // namespace

DeviceSession& RunResources::session(bool ray_query) {
  auto& session = sessions_[ray_query];
  if (!session) session = std::make_unique<DeviceSession>(global_, ray_query);
  return *session;
}

std::shared_ptr<const Mesh> RunResources::mesh(const std::string& path) {
  auto& mesh = meshes_[path];
  if (!mesh) mesh = std::make_shared<const Mesh>(load_ply(path));
  return mesh;
}

std::shared_ptr<const TraceBvh> RunResources::bvh(const std::string& scene, const RunParameters& parameters) {
  auto& bvh = bvhs_[build_key(scene, parameters)];
  if (!bvh) {
    DeviceSession& s = session(false);
    bvh = std::make_shared<const TraceBvh>(build_trace_bvh(s.context, s.pipelines, *mesh(scene), parameters.build,
                                                           encodings_for(parameters.trace), parameters.build_repeat));
  }
  return bvh;
}

std::shared_ptr<const TimedRayQueryBuild> RunResources::ray_query_scene(const std::string& scene,
                                                                        const RunParameters& parameters) {
  auto& built = ray_query_scenes_[build_key(scene, parameters)];
  if (!built)
    built = std::make_shared<const TimedRayQueryBuild>(
        build_ray_query_timed(session(true).context, mesh(scene)->triangles, parameters.build_repeat));
  return built;
}

std::shared_ptr<const EmbreeScene> RunResources::embree_scene(const std::string& scene) {
  auto& built = embree_scenes_[scene];
  if (!built)
    built = std::make_shared<const EmbreeScene>(mesh(scene)->triangles,
                                                std::max(1u, std::thread::hardware_concurrency()));
  return built;
}

nlohmann::ordered_json to_json(const RunSample& sample) {
  auto ms = [](const std::optional<double>& value) -> nlohmann::ordered_json {
    return value ? nlohmann::ordered_json(*value) : nlohmann::ordered_json(nullptr);
  };
  return {{"primary", {{"rays", sample.primary_rays}, {"ms", ms(sample.primary_ms)}}},
          {"secondary", {{"rays", sample.secondary_rays}, {"ms", ms(sample.secondary_ms)}}},
          {"wall_ms", sample.interference.wall_ms},
          {"process_cpu_ms", sample.interference.process_cpu_ms},
          {"steal_ms", ms(sample.interference.steal_ms)}};
}

struct PreparedRun::Tracers {
  bool embree = false, ray_query = false;
  DeviceSession* session = nullptr;  // null for Embree
  std::shared_ptr<const TraceBvh> bvh;
  std::shared_ptr<const TimedRayQueryBuild> driver_scene;
  std::shared_ptr<const EmbreeScene> embree_scene;
  std::optional<GpuTracer> gpu, counting;
  std::optional<EmbreeTracer> embree_tracer;
  TimingSource timing = TimingSource::kHostWall;
  std::uint32_t min_sample_ms = 0;

  RenderResult render(const View& view, std::uint32_t samples) {
    return embree ? embree_tracer->render(view, samples) : gpu->render(view, samples);
  }
};

PreparedRun::PreparedRun(RunResources& resources, RunInputs inputs)
    : resources_(resources), inputs_(std::move(inputs)), tracers_(std::make_unique<Tracers>()) {
  const RunParameters& parameters = inputs_.parameters;
  const TraceConfig& config = parameters.trace;
  Tracers& t = *tracers_;
  t.embree = parameters.backend == "embree";
  t.ray_query = parameters.backend == "ray_query";
  // The device session first: a run on a device that cannot run it fails before any work.
  DeviceSession& session = resources_.session(t.ray_query);
  if (!t.embree) {
    t.session = &session;
    check_workgroup_supported(session.context, config.workgroup);
  }
  mesh_ = resources_.mesh(inputs_.scene);
  views_ = load_views(inputs_.views);
  if (!inputs_.image_dir.empty()) std::filesystem::create_directories(inputs_.image_dir);
  const float ray_offset = ray_offset_for(*mesh_);
  if (t.embree) {
    t.embree_scene = resources_.embree_scene(inputs_.scene);
    t.embree_tracer.emplace(*t.embree_scene, mesh_->triangles, ray_offset, config);
  } else if (t.ray_query) {
    // The driver counts nothing: --counters does not apply (trace.counters is left out).
    t.driver_scene = resources_.ray_query_scene(inputs_.scene, parameters);
    t.gpu.emplace(session.context, session.pipelines, *t.driver_scene->scene, ray_offset, config);
  } else {
    t.bvh = resources_.bvh(inputs_.scene, parameters);
    // Timed renders run the kernel without counters; counters come from one
    // more render per view by a counting kernel without speculation, whose
    // per-ray work does not depend on which rays share a subgroup.
    TraceConfig timed = config;
    timed.counters = false;
    t.gpu.emplace(session.context, session.pipelines, t.bvh->nodes(config), t.bvh->triangles(config),
                  parameters.build.arity, ray_offset, timed);
    if (config.counters)
      t.counting.emplace(session.context, session.pipelines, t.bvh->nodes(config), t.bvh->triangles(config),
                         parameters.build.arity, ray_offset, config);
  }
  // One clock for both kernel modes: the shader clock where the device has
  // one, as the paper timed (docs/measurement.md).
  t.timing = t.embree                  ? TimingSource::kHostWall
             : t.gpu->uses_shader_clock() ? TimingSource::kShaderClock
                                          : TimingSource::kTimestamps;
  t.min_sample_ms = effective_min_sample_ms(session.context, parameters.min_sample_ms);

  // Warm-up: CPU drivers compile pipelines at their first dispatch.
  t.render(views_.front(), 1);
  const RenderFunction render = [&t](const View& view, std::uint32_t samples) { return t.render(view, samples); };
  const RenderCheck check = [config](const RenderResult& result, const RenderSummary& summary, const View& view) {
    check_render(result, summary, view, config);
  };
  const std::vector<std::uint32_t>& renders = inputs_.renders_per_sample;
  if (!renders.empty() && renders.size() != views_.size())
    throw Error(std::to_string(renders.size()) + " renders per sample given for " + std::to_string(views_.size()) +
                    " views (one per view)",
                ExitCode::kUsage);
  for (std::size_t v = 0; v < views_.size(); ++v)
    samplers_.emplace_back(render, check, views_[v], config.bounces, t.timing, t.min_sample_ms,
                           renders.empty() ? std::nullopt : std::optional<std::uint32_t>(renders[v]));
}

std::vector<std::uint32_t> PreparedRun::renders_per_sample() const {
  std::vector<std::uint32_t> renders;
  for (const ViewSampler& sampler : samplers_) renders.push_back(sampler.renders_per_sample());
  return renders;
}

PreparedRun::~PreparedRun() = default;

RunSample PreparedRun::sample() {
  const InterferenceReading start = read_interference();
  RunSample out;
  bool primary_timed = true, secondary_timed = true;
  double primary_ms = 0, secondary_ms = 0;
  for (ViewSampler& sampler : samplers_) {
    const RenderSummary s = sampler.sample();
    out.primary_rays += s.primary.rays;
    out.secondary_rays += s.secondary.rays;
    primary_timed = primary_timed && s.primary.ms.has_value();
    secondary_timed = secondary_timed && s.secondary.ms.has_value();
    primary_ms += s.primary.ms.value_or(0.0);
    secondary_ms += s.secondary.ms.value_or(0.0);
  }
  out.interference = between(start, read_interference());
  if (primary_timed) out.primary_ms = primary_ms;
  if (secondary_timed && out.secondary_rays > 0) out.secondary_ms = secondary_ms;
  interference_.push_back(out.interference);
  return out;
}

nlohmann::ordered_json PreparedRun::finish() {
  if (interference_.empty()) throw Error("the run has no timed sample to report", ExitCode::kUsage);
  const RunParameters& parameters = inputs_.parameters;
  const TraceConfig& config = parameters.trace;
  Tracers& t = *tracers_;
  std::vector<std::vector<RenderSummary>> summaries, counted;
  nlohmann::ordered_json view_list = nlohmann::ordered_json::array(), images = nlohmann::ordered_json::array();
  bool repeatable = true;
  for (const ViewSampler& sampler : samplers_) {
    const View& view = sampler.view();
    const std::vector<RenderSummary>& reps = summaries.emplace_back(sampler.samples());
    repeatable = repeatable && sampler.images_identical();
    if (t.counting) {
      const RenderResult result = t.counting->render(view, 0);
      counted.push_back({summarize(result, config.bounces, t.timing)});
      check_render(result, counted.back().back(), view, config);
    }
    view_list.push_back(view_json(view.name, reps));
    if (const auto path = image_path(inputs_, view, views_.size())) {
      write_pfm(*path, config.resolution.x, config.resolution.y, sampler.first_image());
      images.push_back(path->string());
    }
  }
  std::uint64_t issued = 0, finished = 0;
  for (const auto& view : summaries)
    for (const RenderSummary& s : view) issued += s.issued, finished += s.finished;

  nlohmann::ordered_json trace;
  write_parameters(trace, parameters, "trace", parameters.backend);
  trace["repeat"] = interference_.size();  // the samples taken (`wbvh serve` may take more than --repeat)
  if (t.embree) {
    trace["language"] = "c++ (Embree " + EmbreeScene::version() + ")";
    trace["embree"] = {{"version", EmbreeScene::version()},
                       {"api", EmbreeScene::api()},
                       {"threads", t.embree_scene->threads()},
                       {"scene_flags", "robust"},
                       {"build_ms", t.embree_scene->build_ms()}};
  } else if (t.ray_query) {
    trace["dispatch"] = to_json(t.gpu->dispatch());
    if (t.gpu->uses_shader_clock()) trace["clock_check"] = to_json(t.gpu->clock_check());
    trace["subgroup_size"] = t.session->context.capabilities().subgroup_size;
    trace["intersection"] = "the driver's (rayQueryEXT over opaque triangles, no culling)";
  } else {
    trace["dispatch"] = to_json(t.gpu->dispatch());
    if (t.gpu->uses_shader_clock()) trace["clock_check"] = to_json(t.gpu->clock_check());
    trace["subgroup_size"] = t.session->context.capabilities().subgroup_size;
    trace["fetch_threshold"] = t.gpu->fetch_threshold();
    trace["stack_size"] = effective_stack_size(config);
    trace["stack_bytes"] = effective_stack_size(config) * stack_entry_bytes(config);
    trace["stack_memory"] = find_variant("traversal", config.traversal).stack->memory;
    trace["nodes"]["node_size_bytes"] = t.bvh->node_size_bytes(config);
    trace["nodes"]["bytes"] = t.bvh->node_bytes(config);
    trace["intersection"] = intersection_json();
  }
  trace["albedo"] = kAlbedo;
  trace["timing"] = describe(t.timing);
  trace["clock"] = to_string(t.timing);
  trace["min_sample_ms"] = t.min_sample_ms;
  trace["views"] = view_list;
  trace["primary"] = aggregate_json(summaries, true);
  trace["secondary"] = aggregate_json(summaries, false);
  trace["interference"] = interference_json(interference_);
  trace["rays_issued"] = issued;
  trace["rays_finished"] = finished;
  trace["images_identical_across_repeats"] = repeatable;
  if (t.counting) trace["counters"] = counters_json(counted);
  if (!images.empty()) trace["images"] = images;

  DeviceSession& session = resources_.session(t.ray_query);
  nlohmann::ordered_json doc{
      {"device", describe_device(session.context.physical_device(), session.context.device_index())},
      {"scene", scene_json(*mesh_)}};
  if (t.bvh) {
    doc["build"] = build_json(parameters, t.bvh->build, t.bvh->stats);
    add_build_timing_json(doc["build"], t.bvh->build.stage_ms, t.bvh->timing);
    for (const auto& [encoder, encoded] : t.bvh->encoded) doc["build"][encoder] = encoded.json;
  }
  if (t.driver_scene) doc["build"] = ray_query_build_json(*t.driver_scene);
  doc["trace"] = trace;
  if (!t.embree) {
    const auto pipelines = t.gpu->traversal_pipelines();
    doc["pipeline"] = pipeline_statistics(session.context, pipelines);
    doc["pipeline_compile"] = pipelines_json(session.pipelines);
  }
  return doc;
}

}  // namespace wbvh::cli
