#include "cli/json_blocks.h"

#include "common/layout.h"

namespace wbvh::cli {

nlohmann::ordered_json scene_json(const Mesh& mesh) {
  const gpu::Aabb& b = mesh.bounds;
  nlohmann::ordered_json scene;
  scene["path"] = mesh.path;
  scene["sha256"] = mesh.sha256;
  scene["triangles"] = mesh.triangles.size();
  scene["degenerate"] = mesh.degenerate;
  scene["bounds"]["min"] = {b.min_x, b.min_y, b.min_z};
  scene["bounds"]["max"] = {b.max_x, b.max_y, b.max_z};
  return scene;
}

nlohmann::ordered_json build_json(const RunParameters& parameters, const DeviceBuildResult& result,
                                  const BvhStats& stats) {
  nlohmann::ordered_json build;
  write_parameters(build, parameters, ParameterStage::kBuild, true);
  nlohmann::ordered_json times;
  for (const auto& [stage, ms] : result.stage_ms) times[stage] = ms;
  build["widen_mode"] = "dispatch_per_level";
  build["node_size_bytes"] = gpu::wide_node_bytes(parameters.build.arity);
  build["morton_bits"] = 30;
  build["times_ms"] = times;
  build["ploc_iterations"] = result.ploc_iterations;
  build["widen_levels"] = result.widen_levels;
  build["stats"] = to_json(stats);
  return build;
}

}  // namespace wbvh::cli
