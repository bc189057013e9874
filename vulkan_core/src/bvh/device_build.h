#pragma once
#include <cstdint>
#include <map>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "bvh/bvh.h"
#include "bvh/cwbvh_encode.h"
#include "bvh/radix_sort.h"
#include "params/build_config.h"
#include "device/buffer.h"
#include "device/context.h"
#include "device/pipeline.h"

namespace wbvh {

// The BVH built on the device (bvh/README.md), left in device buffers for
// traversal, with per-stage device times.
struct DeviceBvh {
  std::uint32_t arity = 0;
  std::uint32_t node_count = 0;
  std::uint32_t triangle_count = 0;
  std::optional<Buffer> nodes;         // node_count wide nodes (layout.h)
  std::optional<Buffer> triangles;     // reordered
  std::optional<Buffer> triangle_ids;  // original index of each reordered triangle

  WideBvh download() const;
};

// What one stage of a build asked of the host (device/context.h): fence
// waits (each a host round trip, staged transfers' included), the host's
// reads of device results, and dispatches recorded.
struct StageActivity {
  std::uint64_t host_syncs = 0, readbacks = 0, dispatches = 0;
};

// How PLOC++ and the wide conversion loop without the host
// (bvh/README.md): one persistent dispatch each, or per iteration (level)
// dispatches recorded ahead in batches, whose surplus workgroups exit at
// once. kAuto: recorded on CPU drivers (their threads share a spin barrier
// well only while the CPUs are otherwise idle), persistent on GPUs.
enum class DeviceLoop { kAuto, kPersistent, kRecorded };
std::string to_string(DeviceLoop loop);

// A persistent kernel's dispatch (bvh/persistent.glsl): workgroups
// launched, and those occupancy discovery admitted.
struct PersistentDispatch {
  std::uint32_t workgroups = 0, discovered = 0;
};

struct DeviceBuildResult {
  DeviceBvh bvh;
  std::uint32_t ploc_iterations = 0;
  std::uint32_t widen_levels = 0;
  // bounds, morton, sort, ploc|lbvh, collapse, widen, cwbvh_encode (when encoded); "total"
  std::map<std::string, double> stage_ms;
  std::map<std::string, StageActivity> activity;  // the stages of stage_ms; "total" their sum
  DeviceLoop loop = DeviceLoop::kAuto;  // the one the build ran (never kAuto)
  RadixShape radix_shape = RadixShape::kAuto;  // the sort's (never kAuto)
  std::map<std::string, PersistentDispatch> persistent;  // kPersistent: "ploc" (PLOC++ builds of N > 1), "widen"
  std::optional<DeviceCwbvh> cwbvh;  // DeviceBuildOptions::encode_cwbvh only
  // Intermediate results, downloaded only when asked (tests compare them
  // with the CPU reference stage by stage).
  std::optional<MortonResult> morton;
  std::optional<SortResult> sort;
  std::optional<BinaryBvh> binary;
  std::optional<CollapseResult> collapse;
};


struct DeviceBuildOptions {
  bool keep_intermediates = false;
  DeviceLoop loop = DeviceLoop::kAuto;
  RadixShape radix_shape = RadixShape::kAuto;
  // The recorded loop's batches, iterations and levels per submission (0:
  // the defaults); tests make them small to run several.
  std::uint32_t batch_iterations = 0, batch_levels = 0;
  // Also encode the CWBVH of the 8-wide tree (bvh/cwbvh_encode.h), stage
  // "cwbvh_encode", in the wide conversion's submission.
  bool encode_cwbvh = false;
  // The treelet restructuring's subgroup barriers, which CPU drivers skip
  // (their lanes run in lockstep; device_build.cpp): tests run them there too.
  bool treelet_barriers = false;
};

// Builds the BVH of `triangles` on the device of `context`.
DeviceBuildResult build_on_device(const Context& context, PipelineCache& pipelines,
                                  std::span<const gpu::Triangle> triangles, const BuildConfig& config,
                                  const DeviceBuildOptions& options = {});

// A build timed as the paper's: one cold build first (CPU drivers compile
// the kernels at their first dispatch, and pipelines are created on first
// use), then `warm_builds` timed builds. `result` is the last build, its
// stage_ms the medians over the warm builds (the cold build's when there are
// none).
struct BuildTiming {
  double cold_host_ms = 0;                                      // wall time of the cold build
  std::vector<double> host_samples_ms;                          // wall time of each warm build
  std::map<std::string, std::vector<double>> stage_samples_ms;  // device time per stage, per warm build
};
struct TimedBuild {
  DeviceBuildResult result;
  BuildTiming timing;
};
TimedBuild build_timed(const Context& context, PipelineCache& pipelines, std::span<const gpu::Triangle> triangles,
                       const BuildConfig& config, std::uint32_t warm_builds, bool keep_intermediates,
                       DeviceLoop loop = DeviceLoop::kAuto, RadixShape radix_shape = RadixShape::kAuto,
                       bool encode_cwbvh = false);
DeviceLoop device_loop_from_string(const std::string& name);  // throws wbvh::Error

}  // namespace wbvh
