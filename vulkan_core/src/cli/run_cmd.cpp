// `wbvh run`: path-trace the views of a scene through the wide BVH (or with
// Embree, --backend embree, or the driver's ray queries, --backend ray_query)
// and report MRays/s of primary and secondary rays: prepare, --repeat timed
// samples of every view, finish (cli/prepared_run.h; `wbvh serve` runs the
// same steps on request).
#include <cstdio>
#include <memory>

#include "cli/parameter_options.h"
#include "cli/prepared_run.h"
#include "common/json_output.h"

namespace wbvh::cli {
namespace {

struct Options {
  RunInputs inputs;
  std::unique_ptr<ParameterOptions> parameters;
};

void print_text(const RunInputs& inputs, const nlohmann::ordered_json& doc) {
  const RunParameters& p = inputs.parameters;
  const nlohmann::ordered_json& trace = doc["trace"];
  std::printf("%s, %zu view(s), %ux%u, %u spp, %u bounces, %s\n", inputs.scene.c_str(), trace["views"].size(),
              p.trace.resolution.x, p.trace.resolution.y, p.trace.spp, p.trace.bounces,
              p.backend == "embree"      ? "Embree"
              : p.backend == "ray_query" ? ("ray query, " + to_string(p.trace.kernel) + " kernel").c_str()
                                         : ("arity " + std::to_string(p.build.arity) + ", " +
                                            to_string(p.trace.kernel) + " kernel")
                                               .c_str());
  auto print = [](const char* kind, const nlohmann::ordered_json& j) {
    if (j["mrps"].is_null()) std::printf("  %-9s %12llu rays\n", kind, j["rays"].get<unsigned long long>());
    else std::printf("  %-9s %12llu rays  %8.3f MRays/s (median)\n", kind, j["rays"].get<unsigned long long>(),
                     j["mrps"].get<double>());
  };
  print("primary", trace["primary"]);
  print("secondary", trace["secondary"]);
}

}  // namespace

void add_run_options(CLI::App& sub, RunInputs& inputs, std::unique_ptr<ParameterOptions>& parameters) {
  sub.add_option("--scene", inputs.scene, "Binary little-endian PLY mesh")->required();
  sub.add_option("--views", inputs.views, "Camera views JSON")->required();
  parameters = std::make_unique<ParameterOptions>(sub, "run", default_parameters());
  sub.add_option("--image", inputs.image, "Write the image as PFM (several views: NAME.VIEW.pfm)");
  sub.add_option("--image-dir", inputs.image_dir, "Write VIEW.pfm per view into this directory");
}

namespace {

CommandAction setup(CLI::App& sub, GlobalOptions& global) {
  auto o = std::make_shared<Options>();
  add_run_options(sub, o->inputs, o->parameters);
  return [&global, o] {
    o->inputs.parameters = o->parameters->values();
    RunResources resources(global);
    PreparedRun run(resources, o->inputs);
    for (std::uint32_t r = 0; r < o->inputs.parameters.trace.repeat; ++r) run.sample();
    const nlohmann::ordered_json doc = run.finish();
    if (global.json) emit_json(doc);
    else print_text(o->inputs, doc);
    return 0;
  };
}

}  // namespace
WBVH_COMMAND("run", "Path-trace the views of a scene and report MRays/s of primary and secondary rays", setup);
}  // namespace wbvh::cli
