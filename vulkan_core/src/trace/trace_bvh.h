#pragma once
#include "build/bvh.h"
#include "build/config.h"
#include "build/device_build.h"
#include "build/stats.h"
#include "device/context.h"
#include "device/pipeline.h"
#include "scene/mesh.h"

namespace wbvh {

// The BVH a trace runs on, built on the device and left in its buffers; the
// downloaded copy gives the statistics and maps triangle ids for verify.
struct TraceBvh {
  DeviceBuildResult build;
  WideBvh wide;
  BvhStats stats;
};

TraceBvh build_trace_bvh(const Context& context, PipelineCache& pipelines, const Mesh& mesh, const BuildConfig& config);

// How far secondary rays start off the surface for this scene.
float ray_offset_for(const Mesh& mesh);

}  // namespace wbvh
