#pragma once
#include <cstdint>
#include <optional>
#include <vector>

#include "device/buffer.h"
#include "device/commands.h"
#include "device/context.h"
#include "device/pipeline.h"
#include "device/timestamps.h"
#include "scene/views.h"
#include "device/dispatch_size.h"
#include "trace/render_result.h"
#include "params/trace_config.h"
#include "trace/shader_clock.h"

namespace wbvh {

class RayQueryScene;

// The specialization constants of the traversal kernels (trace/traverse*,
// trace/single*, both languages), indexed by the ids in layout.h (kSpec*);
// `fetch_threshold` is effective_fetch_threshold's.
std::vector<std::uint32_t> traversal_specialization(const TraceConfig& config, std::uint32_t arity,
                                                    std::uint32_t fetch_threshold);

// The wavefront path tracer on the device, over a wide BVH already in device
// buffers (nodes and reordered triangles, layout.h), or over the driver's
// acceleration structures (--backend ray_query: the same generate and shade
// stages, the traversal by ray queries).
class GpuTracer {
 public:
  // Refuses a workgroup the device cannot run (ExitCode::kUnsupported)
  // before creating anything. The BVH buffers must outlive the tracer.
  GpuTracer(const Context& context, PipelineCache& pipelines, const Buffer& nodes, const Buffer& triangles,
            std::uint32_t arity, float ray_offset, const TraceConfig& config);
  // The driver traverses `scene`, which must outlive the tracer; the config's
  // node format, stack and fetch threshold do not apply, nor its counters.
  GpuTracer(const Context& context, PipelineCache& pipelines, const RayQueryScene& scene, float ray_offset,
            const TraceConfig& config);

  // Renders `view` with `samples` samples per pixel (the config's spp when 0).
  RenderResult render(const View& view, std::uint32_t samples = 0);

  // Persistent workgroups of the traversal (separated) or of the single
  // kernel, with what occupancy discovery admitted in the renders so far.
  const DispatchSize& dispatch() const { return dispatch_; }
  // The shader clock against the timestamps over the renders so far (with
  // the shader clock only).
  const ClockCheck& clock_check() const { return clock_check_; }
  std::uint32_t fetch_threshold() const { return fetch_threshold_; }
  bool uses_shader_clock() const { return shader_clock_; }
  // The pipelines that traverse (for pipeline-executable statistics).
  std::vector<const Pipeline*> traversal_pipelines() const;

 private:
  // `nodes` is bound at kBindingNodes; the kernels read `nodes_address` (the
  // wide nodes', or the TLAS's for ray queries).
  GpuTracer(const Context& context, PipelineCache& pipelines, const Buffer& nodes, VkDeviceAddress nodes_address,
            const Buffer& triangles, std::uint32_t arity, bool ray_query, float ray_offset, const TraceConfig& config);
  gpu::TracePush push_constants(const View& view, std::uint32_t samples) const;
  void record_separated(Commands& commands, Timestamps& timestamps, gpu::TracePush push,
                        std::uint32_t samples);
  // Records what the single kernel's occupancy discovery admitted; refuses
  // fewer than --persistent-workgroups asked for (ExitCode::kUnsupported).
  void record_discovery(std::uint32_t discovered);
  // Dispatches a trace kernel with every buffer bound (layout.h's kBinding*).
  void dispatch(Commands& commands, const Pipeline& pipeline, const gpu::TracePush& push,
                std::uint32_t workgroups) const;

  const Context& context_;
  TraceConfig config_;
  const Buffer& nodes_;      // bound, but the kernels read them through their addresses
  VkDeviceAddress nodes_address_;
  const Buffer& triangles_;
  float ray_offset_;
  bool shader_clock_;
  std::uint32_t fetch_threshold_;
  DispatchSize dispatch_;
  ClockCheck clock_check_;
  const Pipeline* generate_ = nullptr;
  const Pipeline* traverse_ = nullptr;
  const Pipeline* shade_ = nullptr;
  const Pipeline* single_ = nullptr;
  std::uint32_t ray_regions_, hit_regions_;
  Buffer rays_, hits_, paths_, state_, image_;
};

}  // namespace wbvh
