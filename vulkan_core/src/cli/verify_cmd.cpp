// `wbvh verify`: every chosen arity x kernel x workgroup traces the views of
// a scene; the hit distance of every primary and secondary ray must agree
// with Embree on exactly the same rays (the device's own, recorded launch by
// launch).
#include <algorithm>
#include <cstdio>
#include <memory>
#include <thread>

#include "cli/build_options.h"
#include "cli/session.h"
#include "common/error.h"
#include "common/json_output.h"
#include "device/info.h"
#include "scene/ply.h"
#include "scene/views.h"
#include "trace/embree_scene.h"
#include "trace/gpu_tracer.h"
#include "trace/trace_bvh.h"
#include "trace/trace_options.h"
#include "trace/verify.h"

namespace wbvh::cli {
namespace {

struct Options {
  std::string scene, views, builder;
  std::vector<std::uint32_t> arities{2, 4, 6, 8};
  std::vector<std::string> kernels{"separated", "single"};
  std::vector<std::string> workgroups{"32x2"};
  std::vector<std::string> nodes{"full", "quantized"};
  BuildConfig build;
  TraceConfig trace;
  TraceFlags flags;
  double tolerance = 1e-4;
  double max_disagreement = 1e-5;
};

struct Variant {
  std::uint32_t arity;
  KernelMode kernel;
  Extent2 workgroup;
  NodeFormat nodes;
};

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
  o->trace.spp = 1;
  o->flags.resolution = "64x64";
  sub.add_option("--scene", o->scene, "Binary little-endian PLY mesh")->required();
  sub.add_option("--views", o->views, "Camera views JSON")->required();
  add_build_options(sub, o->build, o->builder);
  sub.remove_option(sub.get_option("--arity"));  // verify takes a list
  sub.add_option("--arity", o->arities, "Arities to verify")
      ->check(CLI::IsMember({2, 4, 6, 8}))
      ->delimiter(',')
      ->capture_default_str();
  sub.add_option("--kernel", o->kernels, "Kernel modes to verify")
      ->check(CLI::IsMember({"separated", "single"}))
      ->delimiter(',')
      ->capture_default_str();
  sub.add_option("--workgroup", o->workgroups, "Workgroup sizes XxY to verify")->delimiter(',')->capture_default_str();
  sub.add_option("--nodes", o->nodes, "Node layouts to verify")
      ->check(CLI::IsMember({"full", "quantized"}))
      ->delimiter(',')
      ->capture_default_str();
  add_trace_options(sub, o->trace, o->flags, false);
  sub.add_option("--language", o->trace.language, "Traversal kernel language: glsl or slang")
      ->check(CLI::IsMember({"glsl", "slang"}))
      ->capture_default_str();
  sub.add_option("--tolerance", o->tolerance, "Largest relative difference of hit distances that agrees")
      ->capture_default_str();
  sub.add_option("--max-disagreement", o->max_disagreement, "Largest fraction of rays allowed to disagree")
      ->capture_default_str();

  return [&global, o] {
    o->build.builder = builder_from_string(o->builder);
    TraceConfig config = o->trace;
    config.resolution = parse_extent(o->flags.resolution, "--resolution");
    config.record = true;
    config.repeat = 1;
    validate(config);
    std::vector<Variant> variants;
    for (std::uint32_t arity : o->arities)
      for (const auto& kernel : o->kernels)
        for (const auto& wg : o->workgroups)
          for (const auto& nodes : o->nodes)
            variants.push_back(
                {arity, kernel_mode_from_string(kernel), parse_extent(wg, "--workgroup"), node_format_from_string(nodes)});

    DeviceSession session(global);
    for (const Variant& v : variants) check_workgroup_supported(session.context, v.workgroup);  // before any work
    const Mesh mesh = load_ply(o->scene);
    const std::vector<View> views = load_views(o->views);
    const EmbreeScene embree(mesh.triangles, std::max(1u, std::thread::hardware_concurrency()));

    nlohmann::ordered_json results = nlohmann::ordered_json::array();
    bool passed = true;
    std::optional<TraceBvh> bvh;
    const bool quantized =
        std::any_of(variants.begin(), variants.end(), [](const Variant& v) { return v.nodes == NodeFormat::kQuantized; });
    for (const Variant& v : variants) {
      if (!bvh || bvh->wide.arity != v.arity) {
        BuildConfig build = o->build;
        build.arity = v.arity;
        bvh.reset();
        bvh.emplace(build_trace_bvh(session.context, session.pipelines, mesh, build, quantized));
      }
      config.kernel = v.kernel;
      config.workgroup = v.workgroup;
      config.nodes = v.nodes;
      GpuTracer tracer(session.context, session.pipelines, bvh->nodes(v.nodes), *bvh->build.bvh.triangles, v.arity,
                       ray_offset_for(mesh), config);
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
              .add(compare_hits(render.rays[slot], render.hits[slot], reference, bvh->wide.triangle_ids,
                                o->tolerance, what));
        }
      }
      HitAgreement all = primary;
      all.add(secondary);
      const bool ok = all.disagreement_fraction() <= o->max_disagreement && issued == finished && overflows == 0;
      passed = passed && ok;
      results.push_back({{"arity", v.arity},
                         {"kernel", to_string(v.kernel)},
                         {"language", config.language},
                         {"workgroup", {v.workgroup.x, v.workgroup.y}},
                         {"nodes", to_string(v.nodes)},
                         {"dispatch", to_json(tracer.dispatch())},
                         {"primary", agreement_json(primary)},
                         {"secondary", agreement_json(secondary)},
                         {"rays_issued", issued},
                         {"rays_finished", finished},
                         {"stack_overflows", overflows},
                         {"passed", ok}});
      std::fprintf(global.json ? stderr : stdout,
                   "arity %u %-9s %ux%-4u %-9s %8llu rays, %llu disagree (%.2e), %llu id ties, issued %llu finished %llu, "
                   "%llu stack overflows: %s\n",
                   v.arity, to_string(v.kernel).c_str(), v.workgroup.x, v.workgroup.y, to_string(v.nodes).c_str(),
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
                  {{"tolerance", o->tolerance},
                   {"max_disagreement", o->max_disagreement},
                   {"resolution", {config.resolution.x, config.resolution.y}},
                   {"spp", config.spp},
                   {"bounces", config.bounces},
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
