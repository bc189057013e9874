// `wbvh run`: path-trace the views of a scene through the wide BVH (or with
// Embree, --backend embree, or the driver's ray queries, --backend ray_query)
// and report MRays/s of primary and secondary rays.
#include <cstdio>
#include <filesystem>
#include <memory>
#include <optional>
#include <thread>

#include "cli/json_blocks.h"
#include "cli/parameter_options.h"
#include "cli/session.h"
#include "common/error.h"
#include "common/json_output.h"
#include "device/info.h"
#include "measure/pipeline_stats.h"
#include "measure/ray_timing.h"
#include "measure/sampling.h"
#include "scene/ply.h"
#include "scene/views.h"
#include "trace/embree_tracer.h"
#include "trace/gpu_tracer.h"
#include "trace/image.h"
#include "trace/ray_query_scene.h"
#include "trace/trace_bvh.h"

namespace wbvh::cli {
namespace {

struct Options {
  std::string scene, views, image, image_dir;
  std::unique_ptr<ParameterOptions> parameters;
};

// Where the image of `view` goes: --image-dir/VIEW.pfm, --image as given
// for a single view, else --image with the view name before the extension.
std::optional<std::filesystem::path> image_path(const Options& o, const View& view, std::size_t view_count) {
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

CommandAction setup(CLI::App& sub, GlobalOptions& global) {
  auto o = std::make_shared<Options>();
  sub.add_option("--scene", o->scene, "Binary little-endian PLY mesh")->required();
  sub.add_option("--views", o->views, "Camera views JSON")->required();
  o->parameters = std::make_unique<ParameterOptions>(sub, "run", default_parameters());
  sub.add_option("--image", o->image, "Write the image as PFM (several views: NAME.VIEW.pfm)");
  sub.add_option("--image-dir", o->image_dir, "Write VIEW.pfm per view into this directory");

  return [&global, o] {
    const RunParameters parameters = o->parameters->values();
    const BuildConfig& build = parameters.build;
    const TraceConfig& config = parameters.trace;
    const bool embree = parameters.backend == "embree";
    const bool ray_query = parameters.backend == "ray_query";

    DeviceSession session(global, ray_query);
    if (!embree) check_workgroup_supported(session.context, config.workgroup);  // before any work
    const Mesh mesh = load_ply(o->scene);
    const std::vector<View> views = load_views(o->views);
    if (!o->image_dir.empty()) std::filesystem::create_directories(o->image_dir);

    std::optional<TraceBvh> bvh;
    std::optional<TimedRayQueryBuild> driver_scene;
    std::optional<GpuTracer> gpu_tracer, counting_tracer;
    std::optional<EmbreeScene> embree_scene;
    std::optional<EmbreeTracer> embree_tracer;
    if (embree) {
      embree_scene.emplace(mesh.triangles, std::max(1u, std::thread::hardware_concurrency()));
      embree_tracer.emplace(*embree_scene, mesh.triangles, ray_offset_for(mesh), config);
    } else if (ray_query) {
      // The driver counts nothing: --counters does not apply (trace.counters is left out).
      driver_scene.emplace(build_ray_query_timed(session.context, mesh.triangles, parameters.build_repeat));
      gpu_tracer.emplace(session.context, session.pipelines, *driver_scene->scene, ray_offset_for(mesh), config);
    } else {
      bvh.emplace(build_trace_bvh(session.context, session.pipelines, mesh, build, encodings_for(config),
                                  parameters.build_repeat));
      // Timed renders run the kernel without counters; counters come from one
      // more render per view by a counting kernel without speculation, whose
      // per-ray work does not depend on which rays share a subgroup.
      TraceConfig timed = config;
      timed.counters = false;
      gpu_tracer.emplace(session.context, session.pipelines, bvh->nodes(config), bvh->triangles(config),
                         build.arity, ray_offset_for(mesh), timed);
      if (config.counters)
        counting_tracer.emplace(session.context, session.pipelines, bvh->nodes(config), bvh->triangles(config),
                                build.arity, ray_offset_for(mesh), config);
    }
    const RenderFunction render = [&](const View& view, std::uint32_t samples) {
      return embree ? embree_tracer->render(view, samples) : gpu_tracer->render(view, samples);
    };
    // One clock for both kernel modes: the shader clock where the device has
    // one, as the paper timed (docs/measurement.md).
    const TimingSource timing = embree                             ? TimingSource::kHostWall
                                : gpu_tracer->uses_shader_clock() ? TimingSource::kShaderClock
                                                                  : TimingSource::kTimestamps;
    const std::uint32_t min_sample_ms = effective_min_sample_ms(session.context, parameters.min_sample_ms);

    // Warm-up: CPU drivers compile pipelines at their first dispatch.
    render(views.front(), 1);
    std::vector<std::vector<RenderSummary>> summaries, counted;
    nlohmann::ordered_json view_list = nlohmann::ordered_json::array(), images = nlohmann::ordered_json::array();
    bool repeatable = true;
    const RenderCheck check = [&config](const RenderResult& result, const RenderSummary& summary, const View& view) {
      check_render(result, summary, view, config);
    };
    for (const View& view : views) {
      ViewSamples sampled = sample_view(render, check, view, config.repeat, config.bounces, timing, min_sample_ms);
      const std::vector<RenderSummary>& reps = summaries.emplace_back(std::move(sampled.samples));
      const std::vector<float>& first_image = sampled.first_image;
      repeatable = repeatable && sampled.images_identical;
      if (counting_tracer) {
        const RenderResult result = counting_tracer->render(view, 0);
        counted.push_back({summarize(result, config.bounces, timing)});
        check_render(result, counted.back().back(), view, config);
      }
      view_list.push_back(view_json(view.name, reps));
      if (const auto path = image_path(*o, view, views.size())) {
        write_pfm(*path, config.resolution.x, config.resolution.y, first_image);
        images.push_back(path->string());
      }
    }
    std::uint64_t issued = 0, finished = 0;
    for (const auto& view : summaries)
      for (const RenderSummary& s : view) issued += s.issued, finished += s.finished;

    nlohmann::ordered_json trace;
    write_parameters(trace, parameters, "trace", parameters.backend);
    if (embree) {
      trace["language"] = "c++ (Embree " + EmbreeScene::version() + ")";
      trace["embree"] = {{"version", EmbreeScene::version()},
                         {"api", EmbreeScene::api()},
                         {"threads", embree_scene->threads()},
                         {"scene_flags", "robust"},
                         {"build_ms", embree_scene->build_ms()}};
    } else if (ray_query) {
      trace["dispatch"] = to_json(gpu_tracer->dispatch());
      if (gpu_tracer->uses_shader_clock()) trace["clock_check"] = to_json(gpu_tracer->clock_check());
      trace["subgroup_size"] = session.context.capabilities().subgroup_size;
      trace["intersection"] = "the driver's (rayQueryEXT over opaque triangles, no culling)";
    } else {
      trace["dispatch"] = to_json(gpu_tracer->dispatch());
      if (gpu_tracer->uses_shader_clock()) trace["clock_check"] = to_json(gpu_tracer->clock_check());
      trace["subgroup_size"] = session.context.capabilities().subgroup_size;
      trace["fetch_threshold"] = gpu_tracer->fetch_threshold();
      trace["stack_size"] = effective_stack_size(config);
      trace["stack_bytes"] = effective_stack_size(config) * stack_entry_bytes(config);
      trace["stack_memory"] = find_variant("traversal", config.traversal).stack->memory;
      trace["nodes"]["node_size_bytes"] = bvh->node_size_bytes(config);
      trace["nodes"]["bytes"] = bvh->nodes(config).bytes();
      trace["intersection"] = intersection_json();
    }
    trace["albedo"] = kAlbedo;
    trace["timing"] = describe(timing);
    trace["clock"] = to_string(timing);
    trace["min_sample_ms"] = min_sample_ms;
    trace["views"] = view_list;
    trace["primary"] = aggregate_json(summaries, true);
    trace["secondary"] = aggregate_json(summaries, false);
    trace["rays_issued"] = issued;
    trace["rays_finished"] = finished;
    trace["images_identical_across_repeats"] = repeatable;
    if (counting_tracer) trace["counters"] = counters_json(counted);
    if (!images.empty()) trace["images"] = images;

    if (global.json) {
      nlohmann::ordered_json doc{
          {"device", describe_device(session.context.physical_device(), session.context.device_index())},
          {"scene", scene_json(mesh)}};
      if (bvh) {
        doc["build"] = build_json(parameters, bvh->build, bvh->stats);
        add_build_timing_json(doc["build"], bvh->build.stage_ms, bvh->timing);
        for (const auto& [encoder, encoded] : bvh->encoded) doc["build"][encoder] = encoded.json;
      }
      if (driver_scene) doc["build"] = ray_query_build_json(*driver_scene);
      doc["trace"] = trace;
      if (!embree) {
        const auto pipelines = gpu_tracer->traversal_pipelines();
        doc["pipeline"] = pipeline_statistics(session.context, pipelines);
        doc["pipeline_compile"] = pipelines_json(session.pipelines);
      }
      emit_json(doc);
    } else {
      const auto& p = trace["primary"];
      const auto& s = trace["secondary"];
      std::printf("%s, %zu view(s), %ux%u, %u spp, %u bounces, %s\n", o->scene.c_str(), views.size(),
                  config.resolution.x, config.resolution.y, config.spp, config.bounces,
                  embree      ? "Embree"
                  : ray_query ? ("ray query, " + to_string(config.kernel) + " kernel").c_str()
                              : ("arity " + std::to_string(build.arity) + ", " + to_string(config.kernel) + " kernel")
                                    .c_str());
      auto print = [](const char* kind, const nlohmann::ordered_json& j) {
        if (j["mrps"].is_null()) std::printf("  %-9s %12llu rays\n", kind, j["rays"].get<unsigned long long>());
        else std::printf("  %-9s %12llu rays  %8.3f MRays/s (median)\n", kind, j["rays"].get<unsigned long long>(),
                         j["mrps"].get<double>());
      };
      print("primary", p);
      print("secondary", s);
    }
    return 0;
  };
}

}  // namespace
WBVH_COMMAND("run", "Path-trace the views of a scene and report MRays/s of primary and secondary rays", setup);
}  // namespace wbvh::cli
