// `wbvh build`: builds the BVH of a scene on the device and reports its
// statistics and per-stage device times; --check validates the result.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <map>
#include <optional>

#include "bvh/check.h"
#include "bvh/cpu/binned_sah.h"
#include "bvh/cpu/reference.h"
#include "bvh/embree_build.h"
#include "device/dispatch_size.h"
#include "common/statistics.h"
#include "bvh/device_build.h"
#include "bvh/stats.h"
#include "nodes/cwbvh.h"
#include "cli/json_blocks.h"
#include "cli/parameter_options.h"
#include "cli/session.h"
#include "common/error.h"
#include "common/json_output.h"
#include "device/info.h"
#include "scene/ply.h"

namespace wbvh::cli {
namespace {

struct Options {
  std::string scene;
  std::unique_ptr<ParameterOptions> parameters;
  RunParameters values;
  bool check = false;
  bool cwbvh = false;
  std::string inject_fault;
  std::uint32_t repeat = 1;
  std::string device_loop = "auto";
  std::string radix_shape = "auto";
  std::vector<std::string> compare;
};

// Damages the built BVH the way a buggy stage could, so tests can show that
// --check notices (kinds: box, triangle, ref).
void inject_fault(WideBvh& bvh, const std::string& kind) {
  const std::uint32_t child0 = gpu::kWideHeaderWords, child1 = child0 + gpu::kWideChildWords;  // of the root
  if (kind == "box") {
    bvh.nodes[child0 + gpu::kChildMaxWord] = bvh.nodes[child0 + gpu::kChildMinWord];  // max_x = min_x: no extent
  } else if (kind == "triangle") {
    std::swap(bvh.triangle_ids.front(), bvh.triangle_ids.back());
  } else if (kind == "ref") {
    bvh.nodes[child0 + gpu::kChildRefWord] = bvh.nodes[child1 + gpu::kChildRefWord];  // two slots, one subtree
  }
}

CommandAction setup(CLI::App& sub, GlobalOptions& global) {
  auto o = std::make_shared<Options>();
  sub.add_option("--scene", o->scene, "Binary little-endian PLY mesh")->required();
  o->parameters = std::make_unique<ParameterOptions>(sub, "build", default_parameters());
  sub.add_flag("--check", o->check, "Validate the BVH; exit 4 naming the first violation");
  sub.add_flag("--cwbvh", o->cwbvh,
               "Also encode the CWBVH on the device (arity 8; stage cwbvh_encode); with --check, compare it word "
               "for word with the host encoder's");
  sub.add_option("--inject-fault", o->inject_fault, "Damage the result before --check (for testing --check)")
      ->check(CLI::IsMember({"box", "triangle", "ref"}));
  sub.add_option("--device-loop", o->device_loop,
                 "How PLOC++ and the wide conversion loop on the device: persistent (one dispatch each), recorded "
                 "(dispatches per iteration, recorded ahead) or auto (recorded on CPU drivers, else persistent)")
      ->check(CLI::IsMember({"auto", "persistent", "recorded"}))
      ->capture_default_str();
  sub.add_option("--radix-shape", o->radix_shape,
                 "How the radix sort splits the keys: tiles (a workgroup per tile, subgroup ballots), chunks (an "
                 "invocation per chunk) or auto (chunks on CPU drivers, else tiles)")
      ->check(CLI::IsMember({"auto", "tiles", "chunks"}))
      ->capture_default_str();
  sub.add_option("--repeat", o->repeat, "Timed builds after one warm-up build (which compiles the kernels)")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  sub.add_option("--compare", o->compare,
                 "References built from the same mesh: embree (rtcCommitScene time, same thread count as a CPU "
                 "driver), binned-sah (SAH cost of a CPU 32-bin top-down build, collapsed alike), host-cwbvh (the "
                 "host CWBVH encoder on the same tree, --repeat times; needs --cwbvh)")
      ->check(CLI::IsMember({"embree", "binned-sah", "host-cwbvh"}))
      ->delimiter(',');
  return [&global, o] {
    o->values = o->parameters->values();
    const BuildConfig& config = o->values.build;
    if (!o->cwbvh && std::find(o->compare.begin(), o->compare.end(), "host-cwbvh") != o->compare.end())
      throw Error("--compare host-cwbvh needs --cwbvh", ExitCode::kUsage);
    const auto load_start = std::chrono::steady_clock::now();
    const Mesh mesh = load_ply(o->scene);
    const double load_ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - load_start).count();
    DeviceSession session(global);
    // With --repeat 1 and nothing to compare, the only build is the cold one.
    const std::uint32_t warm = o->repeat > 1 || !o->compare.empty() ? o->repeat : 0;
    TimedBuild timed = build_timed(session.context, session.pipelines, mesh.triangles, config, warm, true,
                                   device_loop_from_string(o->device_loop), radix_shape_from_string(o->radix_shape),
                                   o->cwbvh);
    DeviceBuildResult& result = timed.result;
    WideBvh wide = result.bvh.download();
    const BvhStats stats = compute_stats(wide, *result.binary, *result.collapse, config.ct, config.ci);

    nlohmann::ordered_json compare;
    for (const auto& reference : o->compare) {
      if (reference == "embree") {
        const std::uint32_t threads = concurrent_cpu_workgroups();  // as many as the CPU driver runs
        const auto ms = time_embree_build(mesh.triangles, threads, o->repeat);
        compare["embree"] = {{"threads", threads},
                             {"build_ms", median(ms)},
                             {"samples_ms", ms},
                             {"device_over_embree", result.stage_ms.at("total") / median(ms)}};
      } else if (reference == "host-cwbvh") {
        std::vector<double> ms;
        for (std::uint32_t r = 0; r < o->repeat; ++r) ms.push_back(encode_cwbvh(wide).encode_ms);
        compare["host_cwbvh"] = {{"encode_ms", median(ms)},
                                 {"samples_ms", ms},
                                 {"device_over_host", result.stage_ms.at("cwbvh_encode") / median(ms)}};
      } else {
        const BinaryBvh binned = cpu::build_binned_sah(mesh.triangles);
        const CollapseResult collapsed = cpu::collapse(binned, config.ct, config.ci, config.max_leaf_size);
        const double binned_cost = binary_sah_cost(binned, collapsed, config.ct, config.ci);
        compare["binned_sah"] = {{"bins", 32},
                                 {"binary_sah_cost", binned_cost},
                                 {"ours_over_binned", stats.binary_sah_cost / binned_cost}};
      }
    }

    std::string violation;
    if (o->check) {
      if (!o->inject_fault.empty()) inject_fault(wide, o->inject_fault);
      if (auto found = check_wide_bvh(wide, mesh.triangles, config.max_leaf_size)) violation = *found;
      if (o->cwbvh && violation.empty())
        if (auto found = cwbvh_difference(encode_cwbvh(wide), *result.cwbvh)) violation = *found;
    }
    if (global.json) {
      auto scene = scene_json(mesh);
      scene["load_ms"] = load_ms;
      auto build = build_json(o->values, result, stats);
      add_build_timing_json(build, result.stage_ms, timed.timing);
      if (result.cwbvh) build["cwbvh"] = to_json(result.cwbvh->counts());
      nlohmann::ordered_json doc{
          {"device", describe_device(session.context.physical_device(), session.context.device_index())},
          {"scene", scene},
          {"build", build}};
      if (!compare.empty()) doc["compare"] = compare;
      if (o->check) doc["check"] = {{"passed", violation.empty()}, {"violation", violation}};
      emit_json(doc);
    } else {
      std::printf("%s: %zu triangles, %s arity %u: %llu nodes, %.2f children/node, %.2f triangles/leaf, SAH %.3f\n",
                  o->scene.c_str(), mesh.triangles.size(), to_string(config.builder).c_str(), config.arity,
                  static_cast<unsigned long long>(stats.internal_nodes), stats.avg_children_per_node,
                  stats.avg_prims_per_leaf, stats.sah_cost);
      for (const auto& [stage, ms] : result.stage_ms) std::printf("  %-10s %9.3f ms\n", stage.c_str(), ms);
      if (o->check && violation.empty()) std::printf("check passed\n");
    }
    if (!violation.empty()) throw Error("--check: " + violation, ExitCode::kCheckFailed);
    return 0;
  };
}

}  // namespace
WBVH_COMMAND("build", "Build the BVH of a scene on the device and report its statistics", setup);
}  // namespace wbvh::cli
