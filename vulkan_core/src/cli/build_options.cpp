#include "cli/build_options.h"

#include "common/layout.h"

namespace wbvh::cli {

void add_build_options(CLI::App& app, BuildConfig& config, std::string& builder) {
  builder = to_string(config.builder);
  app.add_option("--builder", builder, "Binary builder: ploc (PLOC++) or lbvh")
      ->check(CLI::IsMember({"ploc", "lbvh"}))
      ->capture_default_str();
  app.add_option("--arity", config.arity, "Children per wide node: 2, 4, 6 or 8")
      ->check(CLI::IsMember({2, 4, 6, 8}))
      ->capture_default_str();
  app.add_option("--ct", config.ct, "SAH traversal cost c_t of the leaf collapse")->capture_default_str();
  app.add_option("--ci", config.ci, "SAH per-triangle intersection cost c_i")->capture_default_str();
  app.add_option("--ploc-radius", config.ploc_radius, "PLOC++ neighbour search radius")->capture_default_str();
  app.add_option("--max-leaf-size", config.max_leaf_size, "Most triangles in a leaf (1..15)")->capture_default_str();
}

nlohmann::ordered_json build_json(const BuildConfig& config, const DeviceBuildResult& result, const BvhStats& stats) {
  nlohmann::ordered_json times;
  for (const auto& [stage, ms] : result.stage_ms) times[stage] = ms;
  return {{"builder", to_string(config.builder)},
          {"arity", config.arity},
          {"ct", config.ct},
          {"ci", config.ci},
          {"ploc_radius", config.ploc_radius},
          {"max_leaf_size", config.max_leaf_size},
          {"widen_mode", "dispatch_per_level"},
          {"node_size_bytes", gpu::wide_node_bytes(config.arity)},
          {"morton_bits", 30},
          {"times_ms", times},
          {"ploc_iterations", result.ploc_iterations},
          {"widen_levels", result.widen_levels},
          {"stats", to_json(stats)}};
}

}  // namespace wbvh::cli
