#pragma once
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "bvh/config.h"
#include "bvh/device_build.h"
#include "bvh/stats.h"

namespace wbvh::cli {

// The BVH build flags shared by `wbvh build` and `wbvh run`; values land in
// `config` (defaults are BuildConfig's), the builder name in `builder`.
void add_build_options(CLI::App& app, BuildConfig& config, std::string& builder);

// The "build" block of the JSON output: parameters, per-stage device times,
// PLOC iterations and the BVH statistics.
nlohmann::ordered_json build_json(const BuildConfig& config, const DeviceBuildResult& result, const BvhStats& stats);

}  // namespace wbvh::cli
