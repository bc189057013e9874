// `wbvh verify`: every chosen arity x kernel x workgroup traces the views of
// a scene; the hit distance of every primary and secondary ray must agree
// with Embree on exactly the same rays (the device's own, recorded launch by
// launch). --backend ray_query checks the driver's traversal instead, once
// per kernel x workgroup (the other axes do not apply to it).
#include <algorithm>
#include <cstdio>
#include <memory>
#include <numeric>
#include <set>
#include <thread>

#include "cli/json_blocks.h"
#include "cli/parameter_options.h"
#include "cli/session.h"
#include "common/error.h"
#include "common/json_output.h"
#include "device/info.h"
#include "scene/ply.h"
#include "scene/views.h"
#include "trace/embree_scene.h"
#include "trace/gpu_tracer.h"
#include "trace/ray_query_scene.h"
#include "trace/trace_bvh.h"
#include "trace/verify.h"

namespace wbvh::cli {
namespace {

struct Options {
  std::string scene, views;
  std::unique_ptr<ParameterOptions> parameters;
  double tolerance = 1e-4;
  double max_disagreement = 1e-5;
};

// Verify renders small images, one sample per pixel, by default.
RunParameters verify_defaults() {
  RunParameters defaults;
  defaults.trace.spp = 1;
  defaults.trace.resolution = {64, 64};
  return defaults;
}

// The values of the verify axes that apply to the backend and the language,
// for the JSON and the log.
nlohmann::ordered_json variant_json(const RunParameters& v, const std::vector<const Parameter*>& axes) {
  nlohmann::ordered_json j;
  for (const Parameter* p : axes)
    if (applies_to(*p, v.backend)) j[p->name] = parameter_json(*p, v);
  const Parameter& language = find_parameter("language");
  j[language.name] = parameter_json(language, v);
  return j;
}

nlohmann::ordered_json agreement_json(const HitAgreement& a) {
  nlohmann::ordered_json j{{"rays", a.rays},
                           {"disagreements", a.disagreements},
                           {"fraction", a.disagreement_fraction()},
                           {"id_ties", a.id_ties},
                           {"max_relative_error", a.max_relative_error}};
  if (!a.first_disagreement.empty()) j["example"] = a.first_disagreement;
  return j;
}

CommandAction setup(CLI::App& sub, GlobalOptions& global) {
  auto o = std::make_shared<Options>();
  sub.add_option("--scene", o->scene, "Binary little-endian PLY mesh")->required();
  sub.add_option("--views", o->views, "Camera views JSON")->required();
  o->parameters = std::make_unique<ParameterOptions>(sub, "verify", verify_defaults());
  sub.add_option("--tolerance", o->tolerance, "Largest relative difference of hit distances that agrees")
      ->capture_default_str();
  sub.add_option("--max-disagreement", o->max_disagreement, "Largest fraction of rays allowed to disagree")
      ->capture_default_str();

  return [&global, o] {
    std::vector<RunParameters> variants = o->parameters->variants();
    for (RunParameters& v : variants) v.trace.record = true, v.trace.repeat = 1;
    const std::vector<const Parameter*> axes = o->parameters->axes();
    const std::string backend = variants.front().backend;
    if (backend == "embree")
      throw Error("wbvh verify checks a device backend against Embree: --backend embree would compare Embree with "
                  "itself (take gpu or ray_query)");
    const bool ray_query = backend == "ray_query";
    if (ray_query) {  // variants differing only in what the driver ignores are one
      std::set<std::string> seen;
      std::erase_if(variants, [&](const RunParameters& v) { return !seen.insert(variant_json(v, axes).dump()).second; });
    }
    const TraceConfig& first = variants.front().trace;

    DeviceSession session(global, ray_query);
    for (const RunParameters& v : variants) check_workgroup_supported(session.context, v.trace.workgroup);  // before any work
    const Mesh mesh = load_ply(o->scene);
    const std::vector<View> views = load_views(o->views);
    const EmbreeScene embree(mesh.triangles, std::max(1u, std::thread::hardware_concurrency()));

    nlohmann::ordered_json results = nlohmann::ordered_json::array();
    bool passed = true;
    std::optional<TraceBvh> bvh;
    std::optional<BuildConfig> built;
    // The driver's hits name the mesh's own triangle order.
    std::optional<RayQueryScene> driver_scene;
    std::vector<std::uint32_t> mesh_order;
    if (ray_query) {
      driver_scene.emplace(session.context, mesh.triangles);
      mesh_order.resize(mesh.triangles.size());
      std::iota(mesh_order.begin(), mesh_order.end(), 0u);
    }
    for (const RunParameters& v : variants) {
      const TraceConfig& config = v.trace;
      if (!ray_query && (!built || !(*built == v.build))) {
        // Every encoding the variants over this BVH read.
        NodeEncodings encodings;
        for (const RunParameters& w : variants)
          if (w.build == v.build) encodings.add(w.trace);
        bvh.reset();
        bvh.emplace(build_trace_bvh(session.context, session.pipelines, mesh, v.build, encodings));
        built = v.build;
      }
      GpuTracer tracer = ray_query ? GpuTracer(session.context, session.pipelines, *driver_scene, ray_offset_for(mesh),
                                               config)
                                   : GpuTracer(session.context, session.pipelines, bvh->nodes(config),
                                               bvh->triangles(config), v.build.arity, ray_offset_for(mesh), config);
      const std::vector<std::uint32_t>& triangle_ids = ray_query ? mesh_order : bvh->triangle_ids(config);
      HitAgreement primary, secondary;
      std::uint64_t issued = 0, finished = 0, overflows = 0;
      for (const View& view : views) {
        const RenderResult render = tracer.render(view);
        overflows += render.stack_overflows;
        for (std::size_t slot = 0; slot < render.launches.size(); ++slot) {
          issued += render.launches[slot].rays;
          finished += render.launches[slot].finished;
          std::vector<RTCRayHit> reference = EmbreeScene::to_embree(render.rays[slot]);
          embree.intersect(reference, false);
          const bool is_primary = slot % (config.bounces + 1) == 0;
          const std::string what = "view '" + view.name + "' launch " + std::to_string(slot);
          (is_primary ? primary : secondary)
              .add(compare_hits(render.rays[slot], render.hits[slot], reference, triangle_ids, o->tolerance, what));
        }
      }
      HitAgreement all = primary;
      all.add(secondary);
      const bool ok = all.disagreement_fraction() <= o->max_disagreement && issued == finished && overflows == 0;
      passed = passed && ok;
      nlohmann::ordered_json result = variant_json(v, axes);
      result.update(nlohmann::ordered_json{
                         {"dispatch", to_json(tracer.dispatch())},
                         {"primary", agreement_json(primary)},
                         {"secondary", agreement_json(secondary)},
                         {"rays_issued", issued},
                         {"rays_finished", finished},
                         {"stack_overflows", overflows},
                         {"passed", ok}});
      results.push_back(result);
      std::string name = ray_query ? "ray_query " : "";
      for (const Parameter* p : axes)
        if (applies_to(*p, backend)) name += parameter_text(*p, p->get(v)) + " ";
      std::fprintf(global.json ? stderr : stdout,
                   "%s%8llu rays, %llu disagree (%.2e), %llu id ties, issued %llu finished %llu, "
                   "%llu stack overflows: %s\n",
                   name.c_str(),
                   static_cast<unsigned long long>(all.rays), static_cast<unsigned long long>(all.disagreements),
                   all.disagreement_fraction(), static_cast<unsigned long long>(all.id_ties),
                   static_cast<unsigned long long>(issued), static_cast<unsigned long long>(finished),
                   static_cast<unsigned long long>(overflows), ok ? "ok" : "FAILED");
      if (!all.first_disagreement.empty())
        std::fprintf(global.json ? stderr : stdout, "  e.g. %s\n", all.first_disagreement.c_str());
    }
    if (global.json)
      emit_json({{"device", describe_device(session.context.physical_device(), session.context.device_index())},
                 {"scene", scene_json(mesh)},
                 {"verify",
                  {{"backend", backend},
                   {"tolerance", o->tolerance},
                   {"max_disagreement", o->max_disagreement},
                   {"resolution", {first.resolution.x, first.resolution.y}},
                   {"spp", first.spp},
                   {"bounces", first.bounces},
                   {"embree", EmbreeScene::version()},
                   {"variants", results},
                   {"passed", passed}}}});
    if (!passed) throw Error("verify: some variants disagree with Embree (see above)", ExitCode::kCheckFailed);
    return 0;
  };
}

}  // namespace
WBVH_COMMAND("verify", "Check every traversal variant's hits against Embree on the same rays", setup);
}  // namespace wbvh::cli
