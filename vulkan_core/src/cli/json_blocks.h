#pragma once
// Blocks of the JSON documents the subcommands print (docs/json.md); the
// subcommands add their own fields to them.
#include <nlohmann/json.hpp>

#include "bvh/device_build.h"
#include "bvh/stats.h"
#include "params/parameters.h"
#include "scene/mesh.h"

namespace wbvh::cli {

// "scene": path, sha256, triangles, degenerate, bounds {min, max}.
nlohmann::ordered_json scene_json(const Mesh& mesh);

// "build": the build parameters (from the table), per-stage device times,
// PLOC iterations and the BVH statistics.
nlohmann::ordered_json build_json(const RunParameters& parameters, const DeviceBuildResult& result,
                                  const BvhStats& stats);

// The build block's timing: host_ms (median of the warm builds), cold_host_ms,
// repetitions and samples_ms per stage (the stages of `stage_ms`).
void add_build_timing_json(nlohmann::ordered_json& build, const std::map<std::string, double>& stage_ms,
                           const BuildTiming& timing);

// "pipelines": every compute pipeline the process created, with its
// creation (compile) time, in creation order.
nlohmann::ordered_json pipelines_json(const PipelineCache& pipelines);

}  // namespace wbvh::cli
