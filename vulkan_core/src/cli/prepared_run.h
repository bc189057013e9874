#pragma once
// One `wbvh run` in three steps, so that one process can interleave the
// samples of several runs (`wbvh serve`): prepare (load the scene, build
// the BVH, make the tracers, warm up, size the samples), any number of
// timed samples, finish (counters, images, the run's JSON document).
// `wbvh run` is prepare, --repeat samples, finish.
#include <cstdint>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "cli/command.h"
#include "cli/session.h"
#include "measure/interference.h"
#include "measure/sampling.h"
#include "params/parameters.h"
#include "scene/mesh.h"
#include "scene/views.h"
#include "trace/embree_scene.h"
#include "trace/ray_query_scene.h"
#include "trace/trace_bvh.h"

namespace wbvh::cli {

struct RunInputs {
  std::string scene, views, image, image_dir;
  RunParameters parameters;
  // Renders per sample, one per view (`wbvh serve`'s prepare, so that one run
  // prepared in several processes renders alike); empty: each view's probe judges.
  std::vector<std::uint32_t> renders_per_sample;
};

// What the runs of one process share, made on first use and kept: the device
// sessions (with and without the driver's ray tracing), meshes by path, and
// the built BVHs and Embree scenes by scene and build parameters. A BVH built
// once serves every run with its build parameters, which all report that
// one build's times (docs/measurement.md).
class RunResources {
 public:
  explicit RunResources(const GlobalOptions& global) : global_(global) {}
  DeviceSession& session(bool ray_query);
  std::shared_ptr<const Mesh> mesh(const std::string& path);
  std::shared_ptr<const TraceBvh> bvh(const std::string& scene, const RunParameters& parameters);
  std::shared_ptr<const TimedRayQueryBuild> ray_query_scene(const std::string& scene, const RunParameters& parameters);
  std::shared_ptr<const EmbreeScene> embree_scene(const std::string& scene);

 private:
  const GlobalOptions& global_;
  std::map<bool, std::unique_ptr<DeviceSession>> sessions_;
  std::map<std::string, std::shared_ptr<const Mesh>> meshes_;
  std::map<std::string, std::shared_ptr<const TraceBvh>> bvhs_;
  std::map<std::string, std::shared_ptr<const TimedRayQueryBuild>> ray_query_scenes_;
  std::map<std::string, std::shared_ptr<const EmbreeScene>> embree_scenes_;
};

// What one timed sample of every view of a run measured: rays and time by
// the run's clock per ray kind, and the interference around it.
struct RunSample {
  std::uint64_t primary_rays = 0, secondary_rays = 0;
  std::optional<double> primary_ms, secondary_ms;
  Interference interference;
};
nlohmann::ordered_json to_json(const RunSample& sample);

class PreparedRun {
 public:
  PreparedRun(RunResources& resources, RunInputs inputs);
  ~PreparedRun();
  PreparedRun(const PreparedRun&) = delete;
  PreparedRun& operator=(const PreparedRun&) = delete;

  // One timed sample of every view, in view order.
  RunSample sample();
  std::size_t samples() const { return interference_.size(); }
  std::vector<std::uint32_t> renders_per_sample() const;
  // Counters, images and the document `wbvh run --json` prints (without its
  // schema_version), over every sample taken.
  nlohmann::ordered_json finish();

 private:
  struct Tracers;
  RunResources& resources_;
  RunInputs inputs_;
  std::shared_ptr<const Mesh> mesh_;
  std::vector<View> views_;
  std::unique_ptr<Tracers> tracers_;
  std::vector<ViewSampler> samplers_;
  std::vector<Interference> interference_;
};

}  // namespace wbvh::cli

namespace wbvh::cli {
class ParameterOptions;
// The flags of `wbvh run` (scene, views, the parameter table's, images) on
// `sub`; `wbvh serve` parses a prepare request's arguments with them.
void add_run_options(CLI::App& sub, RunInputs& inputs, std::unique_ptr<ParameterOptions>& parameters);
}  // namespace wbvh::cli
