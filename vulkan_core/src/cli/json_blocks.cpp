#include "cli/json_blocks.h"

#include "common/layout.h"
#include "common/statistics.h"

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
  write_parameters(build, parameters, "build", "gpu");
  nlohmann::ordered_json times;
  for (const auto& [stage, ms] : result.stage_ms) times[stage] = ms;
  build["widen_mode"] = "single_kernel";
  build["node_size_bytes"] = gpu::wide_node_bytes(parameters.build.arity);
  build["morton_bits"] = 30;
  build["times_ms"] = times;
  build["ploc_iterations"] = result.ploc_iterations;
  build["widen_levels"] = result.widen_levels;
  nlohmann::ordered_json syncs, readbacks, dispatches;
  for (const auto& [stage, a] : result.activity) {
    syncs[stage] = a.host_syncs;
    readbacks[stage] = a.readbacks;
    dispatches[stage] = a.dispatches;
  }
  build["host_syncs"] = syncs;
  build["readbacks"] = readbacks;
  build["dispatches"] = dispatches;
  build["device_loop"] = to_string(result.loop);
  build["radix_shape"] = to_string(result.radix_shape);
  for (const auto& [stage, d] : result.persistent)
    build["persistent"][stage] = {{"workgroups", d.workgroups}, {"discovered_workgroups", d.discovered}};
  build["stats"] = to_json(stats);
  return build;
}

void add_build_timing_json(nlohmann::ordered_json& build, const std::map<std::string, double>& stage_ms,
                           const BuildTiming& timing) {
  const bool warm = !timing.host_samples_ms.empty();
  build["host_ms"] = warm ? median(timing.host_samples_ms) : timing.cold_host_ms;
  build["cold_host_ms"] = timing.cold_host_ms;
  build["repetitions"] = warm ? timing.host_samples_ms.size() : 1;
  nlohmann::ordered_json samples;
  for (const auto& [stage, ms] : stage_ms)
    samples[stage] = warm ? timing.stage_samples_ms.at(stage) : std::vector<double>{ms};
  build["samples_ms"] = samples;
}

nlohmann::ordered_json pipelines_json(const PipelineCache& pipelines) {
  nlohmann::ordered_json list = nlohmann::ordered_json::array();
  for (const Pipeline* p : pipelines.created())
    list.push_back({{"shader", p->desc.shader}, {"specialization", p->desc.specialization}, {"compile_ms", p->compile_ms}});
  return list;
}

}  // namespace wbvh::cli
