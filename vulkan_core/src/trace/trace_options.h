#pragma once
// Flags of the trace subcommands (`wbvh run`, `wbvh verify`), shared by the
// CLI files; header-only because only the CLI links CLI11.
#include <CLI/CLI.hpp>
#include <memory>
#include <string>

#include "trace/trace_config.h"

namespace wbvh {

// Text forms of the flags that need parsing after CLI11.
struct TraceFlags {
  std::string resolution = "256x256";
  std::string workgroup = "32x2";
  std::string kernel = "separated";
};

// --spp --bounces --resolution --stack-size --fetch-threshold --counters
// --repeat (with `timed`) into `config`; --workgroup/--kernel are added by
// each subcommand (run takes one, verify a list).
inline void add_trace_options(CLI::App& app, TraceConfig& config, TraceFlags& flags, bool timed) {
  app.add_option("--resolution", flags.resolution, "Image size WxH")->capture_default_str();
  app.add_option("--spp", config.spp, "Samples per pixel")->check(CLI::PositiveNumber)->capture_default_str();
  app.add_option("--bounces", config.bounces, "Diffuse bounces after the primary hit")->capture_default_str();
  app.add_option("--stack-size", config.stack_size, "Traversal stack entries per ray (overflow is an error)")
      ->capture_default_str();
  app.add_option("--fetch-threshold", config.fetch_threshold,
                 "Fetch rays when fewer lanes of a subgroup are busy (0: 20 of 32, scaled to the subgroup size)")
      ->capture_default_str();
  app.add_option("--persistent-workgroups", config.persistent_workgroups,
                 "Single kernel: workgroups of the persistent dispatch (0: as many as are surely resident; "
                 "larger requests are capped to that)")
      ->capture_default_str();
  if (timed) {
    app.add_option("--repeat", config.repeat, "Timed renders of every view (after one warm-up render)")
        ->check(CLI::PositiveNumber)
        ->capture_default_str();
    app.add_flag("--counters", config.counters, "Count nodes visited, boxes and triangles tested (exact)");
  }
}

}  // namespace wbvh
