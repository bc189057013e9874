#include "trace/gpu_tracer.h"

#include <algorithm>
#include <array>
#include <charconv>
#include <cstdlib>
#include <cstring>
#include <string>

#include "common/error.h"
#include "device/commands.h"
#include "device/timestamps.h"
#include "params/parameters.h"
#include "trace/camera.h"
#include "trace/ray_query_scene.h"

namespace wbvh {
namespace {

std::uint32_t ceil_div(std::uint64_t items, std::uint64_t per_group) {
  return static_cast<std::uint32_t>((items + per_group - 1) / per_group);
}

// Single kernel: its own workgroup memory besides a shared stack (participant
// and participants, trace/single_kernel.glsl).
constexpr std::uint64_t kSingleKernelSharedBytes = 8;

RunParameters run_parameters(const TraceConfig& config, std::uint32_t arity, bool ray_query) {
  RunParameters values;
  values.trace = config;
  values.build.arity = ray_query ? BuildConfig{}.arity : arity;  // the driver's structure has none
  values.backend = ray_query ? "ray_query" : "gpu";
  return values;
}

// Validated, and refused before any work if the device cannot run it.
TraceConfig checked(const Context& context, const TraceConfig& config, std::uint32_t arity, bool ray_query) {
  const RunParameters values = run_parameters(config, arity, ray_query);
  check_parameters(values);
  const Variant& variant = tracing_variant(values);
  if (variant.stack && variant.stack->memory == "shared") {
    const std::uint64_t bytes = std::uint64_t{effective_stack_size(config)} * stack_entry_bytes(config) *
                                    config.workgroup.area() +
                                (config.kernel == KernelMode::kSingle ? kSingleKernelSharedBytes : 0);
    const std::uint32_t limit = context.properties().limits.maxComputeSharedMemorySize;
    if (bytes > limit)
      throw Error("--" + variant.parameter + " " + variant.name + ": a stack of " + std::to_string(effective_stack_size(config)) +
                      " entries of " + std::to_string(stack_entry_bytes(config)) + " bytes for each of the " +
                      std::to_string(config.workgroup.area()) + " lanes of a workgroup needs " +
                      std::to_string(bytes) + " bytes of shared memory; " + context.properties().deviceName +
                      " has " + std::to_string(limit) + " (take a smaller --stack-size or --workgroup)",
                  ExitCode::kUnsupported);
  }
  check_workgroup_supported(context, config.workgroup);
  if (!context.capabilities().buffer_device_address || !context.capabilities().shader_int64)
    throw Error(std::string("the trace kernels read the BVH through buffer device addresses in 64-bit words; ") +
                    context.properties().deviceName + " lacks bufferDeviceAddress or shaderInt64",
                ExitCode::kUnsupported);
  const std::uint32_t groups = ceil_div(config.pixels(), config.workgroup.area());
  if (groups > context.properties().limits.maxComputeWorkGroupCount[0])
    throw Error("--resolution with --workgroup needs " + std::to_string(groups) +
                    " workgroups per dispatch; the device allows " +
                    std::to_string(context.properties().limits.maxComputeWorkGroupCount[0]),
                ExitCode::kUnsupported);
  return config;
}

// The test hook WBVH_TEST_TRAVERSAL_SPIN=ARITY:ROUNDS (trace/README.md): busy-loop
// rounds per opened node for traversals of that arity, 0 for any other.
std::uint32_t test_traversal_spin(std::uint32_t arity) {
  const char* env = std::getenv("WBVH_TEST_TRAVERSAL_SPIN");
  if (env == nullptr || *env == '\0') return 0;
  const char* end = env + std::strlen(env);
  std::uint32_t spin_arity = 0, rounds = 0;
  const auto arity_read = std::from_chars(env, end, spin_arity);
  bool parsed = arity_read.ec == std::errc() && arity_read.ptr != end && *arity_read.ptr == ':';
  if (parsed) {
    const auto rounds_read = std::from_chars(arity_read.ptr + 1, end, rounds);
    parsed = rounds_read.ec == std::errc() && rounds_read.ptr == end;
  }
  if (!parsed)
    throw Error(std::string("WBVH_TEST_TRAVERSAL_SPIN ") + env +
                ": must be ARITY:ROUNDS, e.g. 6:200 (a test hook that slows the traversal of one arity)");
  return spin_arity == arity ? rounds : 0;
}

std::uint64_t combine(std::uint32_t lo, std::uint32_t hi) { return (std::uint64_t{hi} << 32) | lo; }

// The generate and shade kernels declare only the workgroup's ids.
std::vector<std::uint32_t> stage_specialization(const TraceConfig& config) {
  std::vector<std::uint32_t> s(std::max(gpu::kSpecWorkgroupX, gpu::kSpecWorkgroupY) + 1);
  s[gpu::kSpecWorkgroupX] = config.workgroup.x;
  s[gpu::kSpecWorkgroupY] = config.workgroup.y;
  return s;
}

// GpuTracer::dispatch lists the buffers in this order, binding i getting the
// i-th: it must be the bindings' own order.
constexpr std::array<std::uint32_t, gpu::kTraceBufferCount> kListedBindings{
    gpu::kBindingNodes, gpu::kBindingTriangles, gpu::kBindingRays,  gpu::kBindingHits,
    gpu::kBindingPaths, gpu::kBindingState,     gpu::kBindingImage};
static_assert([] {
  for (std::uint32_t i = 0; i < kListedBindings.size(); ++i)
    if (kListedBindings[i] != i) return false;
  return true;
}());

}  // namespace

std::vector<std::uint32_t> traversal_specialization(const TraceConfig& config, std::uint32_t arity,
                                                    std::uint32_t fetch_threshold) {
  std::vector<std::uint32_t> s(gpu::kTraceSpecCount);
  s[gpu::kSpecWorkgroupX] = config.workgroup.x;
  s[gpu::kSpecWorkgroupY] = config.workgroup.y;
  s[gpu::kSpecArity] = arity;
  s[gpu::kSpecStackSize] = effective_stack_size(config);
  s[gpu::kSpecCounters] = config.counters ? 1u : 0u;
  s[gpu::kSpecFetchThreshold] = fetch_threshold;
  s[gpu::kSpecQuantized] = config.nodes == NodeFormat::kQuantized ? 1u : 0u;
  s[gpu::kSpecStackEntry] = config.stack_entry == StackEntry::kNodeDistance ? gpu::kStackEntryNodeDistance
                                                                              : gpu::kStackEntryNode;
  s[gpu::kSpecTestTraversalSpin] = test_traversal_spin(arity);
  s[gpu::kSpecTestCountSpeculation] = config.test_count_speculation ? 1u : 0u;
  return s;
}

GpuTracer::GpuTracer(const Context& context, PipelineCache& pipelines, const Buffer& nodes, const Buffer& triangles,
                     std::uint32_t arity, float ray_offset, const TraceConfig& config)
    : GpuTracer(context, pipelines, nodes, nodes.address(), triangles, arity, false, ray_offset, config) {}

GpuTracer::GpuTracer(const Context& context, PipelineCache& pipelines, const RayQueryScene& scene, float ray_offset,
                     const TraceConfig& config)
    : GpuTracer(context, pipelines, scene.tlas_buffer(), scene.tlas_address(), scene.triangles(), 0, true, ray_offset,
                config) {}

GpuTracer::GpuTracer(const Context& context, PipelineCache& pipelines, const Buffer& nodes,
                     VkDeviceAddress nodes_address, const Buffer& triangles, std::uint32_t arity, bool ray_query,
                     float ray_offset, const TraceConfig& config)
    : context_(context),
      config_(checked(context, config, arity, ray_query)),
      nodes_(nodes),
      nodes_address_(nodes_address),
      triangles_(triangles),
      ray_offset_(ray_offset),
      shader_clock_(context.capabilities().shader_device_clock),
      fetch_threshold_(effective_fetch_threshold(config_, context.capabilities().subgroup_size)),
      dispatch_(config_.kernel == KernelMode::kSingle
                    ? single_kernel_workgroups(context, config_.persistent_workgroups,
                                               static_cast<std::uint32_t>(config_.workgroup.area()),
                                               ceil_div(config_.pixels(), config_.workgroup.area()))
                    : traversal_workgroups(device_residency(context), config_.persistent_workgroups,
                                           config_.pixels(), static_cast<std::uint32_t>(config_.workgroup.area()))),
      ray_regions_(config_.record ? config_.launches() : 2),
      hit_regions_(config_.record ? config_.launches() : 1),
      rays_(context, std::uint64_t{ray_regions_} * config_.pixels() * sizeof(gpu::Ray), "rays"),
      hits_(context, std::uint64_t{hit_regions_} * config_.pixels() * sizeof(gpu::Hit), "hits"),
      paths_(context, std::uint64_t{ray_regions_} * config_.pixels() * sizeof(gpu::PathState), "paths"),
      state_(context, 4ull * (gpu::kTraceGlobalsWords + gpu::kTraceSlotWords * config_.launches()), "trace state"),
      image_(context, 3ull * 4 * config_.pixels(), "image") {
  dispatch_.subgroups_per_workgroup =
      ceil_div(config_.workgroup.area(), std::max(1u, context.capabilities().subgroup_size));
  clock_check_.period = shader_clock_period(context.properties().vendorID);
  clock_check_.separated = config_.kernel == KernelMode::kSeparated;
  const std::vector<std::uint32_t> stage = stage_specialization(config_);
  // The ray query kernels take only the workgroup: the rest is the wide BVH's.
  const std::vector<std::uint32_t> traversal =
      ray_query ? stage : traversal_specialization(config_, arity, fetch_threshold_);
  // The variant's kernels (params/variants.json), with the shader clock where the device has one.
  const Variant& variant = tracing_variant(run_parameters(config_, arity, ray_query));
  auto kernel = [&](const char* stage) { return variant.kernel_name(config_.language, stage, shader_clock_); };
  const std::uint32_t push = sizeof(gpu::TracePush);
  if (config_.kernel == KernelMode::kSingle) {
    single_ = &pipelines.get({kernel("single"), traversal, gpu::kTraceBufferCount, push});
  } else {
    generate_ = &pipelines.get({"trace/generate", stage, gpu::kTraceBufferCount, push});
    traverse_ = &pipelines.get({kernel("traverse"), traversal, gpu::kTraceBufferCount, push});
    shade_ = &pipelines.get({"trace/shade", stage, gpu::kTraceBufferCount, push});
  }
}

std::vector<const Pipeline*> GpuTracer::traversal_pipelines() const {
  return {config_.kernel == KernelMode::kSingle ? single_ : traverse_};
}

gpu::TracePush GpuTracer::push_constants(const View& view, std::uint32_t samples) const {
  const CameraFrame f = camera_frame(view, config_.resolution);
  gpu::TracePush p{};
  p.origin_x = f.origin[0], p.origin_y = f.origin[1], p.origin_z = f.origin[2];
  p.corner_x = f.corner[0], p.corner_y = f.corner[1], p.corner_z = f.corner[2];
  p.right_x = f.right[0], p.right_y = f.right[1], p.right_z = f.right[2];
  p.down_x = f.down[0], p.down_y = f.down[1], p.down_z = f.down[2];
  p.ray_offset = ray_offset_;
  p.albedo = kAlbedo;
  p.width = config_.resolution.x;
  p.height = config_.resolution.y;
  p.spp = samples;
  p.bounces = config_.bounces;
  p.ray_regions = ray_regions_;
  p.hit_regions = hit_regions_;
  p.max_rays = config_.pixels();
  p.dispatch_workgroups = dispatch_.workgroups;
  if (dispatch_.discovery) {
    p.discovery_window = dispatch_.discovery->window;
    p.discovery_target = dispatch_.discovery->target;
  }
  const VkDeviceAddress nodes = nodes_address_, triangles = triangles_.address();
  p.nodes_address_lo = static_cast<std::uint32_t>(nodes);
  p.nodes_address_hi = static_cast<std::uint32_t>(nodes >> 32);
  p.triangles_address_lo = static_cast<std::uint32_t>(triangles);
  p.triangles_address_hi = static_cast<std::uint32_t>(triangles >> 32);
  return p;
}

void GpuTracer::dispatch(Commands& commands, const Pipeline& pipeline, const gpu::TracePush& push,
                         std::uint32_t workgroups) const {
  commands.dispatch(pipeline, {&nodes_, &triangles_, &rays_, &hits_, &paths_, &state_, &image_},  // kListedBindings
                    push, workgroups);
}

void GpuTracer::record_separated(Commands& commands, Timestamps& timestamps, gpu::TracePush push,
                                 std::uint32_t samples) {
  const std::uint32_t pixel_groups = ceil_div(config_.pixels(), config_.workgroup.area());
  for (std::uint32_t s = 0; s < samples; ++s) {
    push.sample_index = s;
    push.bounce = 0;
    dispatch(commands, *generate_, push, pixel_groups);
    commands.barrier();
    for (std::uint32_t b = 0; b <= config_.bounces; ++b) {
      push.bounce = b;
      const std::uint32_t slot = s * (config_.bounces + 1) + b;
      // Timestamps bracket the traversal alone.
      timestamps.write(commands, 2 * slot);
      dispatch(commands, *traverse_, push, dispatch_.workgroups);
      timestamps.write(commands, 2 * slot + 1);
      commands.barrier();
      dispatch(commands, *shade_, push, pixel_groups);
      commands.barrier();
    }
  }
}

void GpuTracer::record_discovery(std::uint32_t discovered) {
  if (discovered == 0 || discovered > dispatch_.workgroups)
    throw Error("single kernel: occupancy discovery reported " + std::to_string(discovered) + " of " +
                std::to_string(dispatch_.workgroups) + " launched workgroups");
  dispatch_.discovery->record(discovered);
  const std::uint32_t requested = config_.persistent_workgroups;
  if (requested != 0 && discovered < requested)
    throw Error("--persistent-workgroups " + std::to_string(requested) + ": only " + std::to_string(discovered) +
                    " of the " + std::to_string(requested) + " launched workgroups were running at once on " +
                    context_.properties().deviceName + " (occupancy discovery); ask for at most " +
                    std::to_string(discovered) + ", or 0 for as many as discovery admits",
                ExitCode::kUnsupported);
}

RenderResult GpuTracer::render(const View& view, std::uint32_t samples) {
  if (samples == 0) samples = config_.spp;
  const std::uint32_t launches = samples * (config_.bounces + 1);
  Commands commands(context_);
  // Separated: a pair per traversal dispatch, then the pair around everything.
  const bool separated = config_.kernel == KernelMode::kSeparated;
  Timestamps timestamps(context_, separated ? 2 * launches + 2 : 2);
  const std::uint32_t all_from = timestamps.count() - 2, all_to = timestamps.count() - 1;
  timestamps.reset(commands);
  commands.fill(state_, 0);
  commands.fill(image_, 0);
  commands.barrier();
  const gpu::TracePush push = push_constants(view, samples);
  timestamps.write(commands, all_from);
  if (separated)
    record_separated(commands, timestamps, push, samples);
  else
    dispatch(commands, *single_, push, dispatch_.workgroups);
  timestamps.write(commands, all_to);
  commands.submit_and_wait("trace view '" + view.name + "' (" + to_string(config_.kernel) + " kernel)");

  RenderResult result;
  const auto ticks = timestamps.read();
  result.total_ms = timestamps.elapsed_ms(ticks, all_from, all_to);
  const auto words = state_.download_vector<std::uint32_t>(gpu::kTraceGlobalsWords + gpu::kTraceSlotWords * launches);
  gpu::TraceGlobals globals;
  std::memcpy(&globals, words.data(), sizeof(globals));
  result.stack_overflows = globals.stack_overflows;
  if (!separated) record_discovery(globals.discovered_workgroups);

  result.launches.resize(launches);
  double render_clock_ticks = 0;
  for (std::uint32_t slot = 0; slot < launches; ++slot) {
    gpu::TraceSlot s;
    std::memcpy(&s, words.data() + gpu::kTraceGlobalsWords + gpu::kTraceSlotWords * slot, sizeof(s));
    LaunchResult& launch = result.launches[slot];
    launch.rays = s.ray_count;
    launch.finished = s.finished;
    if (separated) launch.ms = timestamps.elapsed_ms(ticks, 2 * slot, 2 * slot + 1);
    if (s.ray_count > 0) {
      dispatch_.participating_subgroups.record(s.participating_subgroups);
      dispatch_.participating_workgroups.record(s.participating_workgroups);
    }
    // Both readings are relative to the same base: 32-bit wrap-around
    // subtraction. A launch without rays has no participant and no span.
    if (shader_clock_) {
      const std::uint32_t span = s.participating_subgroups > 0 ? s.clock_end - ~s.clock_start_inv : 0u;
      launch.clock_ms = span * clock_check_.period.tick_ns * 1e-6;
      if (separated && span > 0) clock_check_.record(span, launch.ms);
      else render_clock_ticks += span;
    }
    launch.nodes_visited = combine(s.nodes_visited.lo, s.nodes_visited.hi);
    launch.boxes_tested = combine(s.boxes_tested.lo, s.boxes_tested.hi);
    launch.triangles_tested = combine(s.triangles_tested.lo, s.triangles_tested.hi);
  }
  if (shader_clock_ && !separated) clock_check_.record(render_clock_ticks, result.total_ms);
  result.image = image_.download_vector<float>(3ull * config_.pixels());
  for (float& v : result.image) v /= static_cast<float>(samples);
  if (config_.record) {
    result.rays.resize(launches);
    result.hits.resize(launches);
    for (std::uint32_t slot = 0; slot < launches; ++slot) {
      const std::uint32_t count = result.launches[slot].rays;
      result.rays[slot].resize(count);
      result.hits[slot].resize(count);
      rays_.download(result.rays[slot].data(), std::uint64_t{count} * sizeof(gpu::Ray),
                     std::uint64_t{slot} * config_.pixels() * sizeof(gpu::Ray));
      hits_.download(result.hits[slot].data(), std::uint64_t{count} * sizeof(gpu::Hit),
                     std::uint64_t{slot} * config_.pixels() * sizeof(gpu::Hit));
    }
  }
  return result;
}

}  // namespace wbvh
