// The Slang traversal kernel (shaders/trace/slang/, compiled at build time by
// tools/slang_compile) against the GLSL one (shaders/trace/traverse.comp):
// its pipelines build from the same PipelineDesc as the GLSL kernel's (same
// bindings, push constants, specialization constants) without a validation
// message, and it returns the same hits, bit for bit, for the same rays, with
// full and with quantized nodes; counting the timed kernels' speculation, the
// twins make the same traversal decisions in every configuration.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <optional>
#include <string>
#include <vector>

#include "../../tests/device_suite.h"
#include "../../tests/procedural_meshes.h"
#include "bvh/device_build.h"
#include "common/layout.h"
#include "device/buffer.h"
#include "device/commands.h"
#include "device/context.h"
#include "device/embedded_shaders.h"
#include "device/pipeline.h"
#include "nodes/quantize.h"
#include "trace/gpu_tracer.h"
#include "trace/trace_bvh.h"

namespace wbvh {
namespace {

constexpr std::uint32_t kArities[] = {2, 4, 6, 8};
constexpr NodeFormat kNodeFormats[] = {NodeFormat::kFull, NodeFormat::kQuantized};

// What the trace host code passes to "trace/traverse" (gpu_tracer.cpp), the
// shader name aside: its specialization constants for the default 32x2
// workgroup and these settings, every trace buffer, the push constants.
PipelineDesc traversal_desc(const std::string& shader, std::uint32_t arity, std::uint32_t stack_size, bool counters,
                            std::uint32_t fetch_threshold, NodeFormat nodes = NodeFormat::kFull) {
  TraceConfig config;
  config.stack_size = stack_size;
  config.counters = counters;
  config.nodes = nodes;
  return {shader, traversal_specialization(config, arity, fetch_threshold), gpu::kTraceBufferCount,
          static_cast<std::uint32_t>(sizeof(gpu::TracePush))};
}

// The device BVH and, for quantized traversal, its nodes in that layout.
struct TestBvh {
  DeviceBuildResult build;
  std::optional<Buffer> quantized_nodes;
  const Buffer& nodes(NodeFormat format) const {
    return format == NodeFormat::kQuantized ? *quantized_nodes : *build.bvh.nodes;
  }
};

TestBvh build_test_bvh(const Context& context, PipelineCache& pipelines, const std::vector<gpu::Triangle>& triangles,
                       std::uint32_t arity, NodeFormat format) {
  BuildConfig config;
  config.arity = arity;
  TestBvh bvh{build_on_device(context, pipelines, triangles, config), {}};
  if (format == NodeFormat::kQuantized) {
    const std::vector<std::uint32_t> words = quantize_nodes(bvh.build.bvh.download());
    bvh.quantized_nodes.emplace(context, words.size() * 4, "quantized nodes");
    bvh.quantized_nodes->upload(std::span<const std::uint32_t>(words));
  }
  return bvh;
}

bool has_shader(const std::string& name) {
  for (const auto& s : embedded_shaders())
    if (s.name == name) return true;
  return false;
}

// A 32 x 32 grid of quads in the plane z = 0.5 over [0, 1]^2, two triangles
// each: shared edges and vertices that rays below aim at exactly.
std::vector<gpu::Triangle> grid_triangles(std::uint32_t n) {
  std::vector<gpu::Triangle> out;
  const float step = 1.0f / static_cast<float>(n);
  for (std::uint32_t j = 0; j < n; ++j)
    for (std::uint32_t i = 0; i < n; ++i) {
      const float x0 = step * static_cast<float>(i), x1 = step * static_cast<float>(i + 1);
      const float y0 = step * static_cast<float>(j), y1 = step * static_cast<float>(j + 1);
      out.push_back(test::make_triangle(x0, y0, 0.5f, x1, y0, 0.5f, x1, y1, 0.5f));
      out.push_back(test::make_triangle(x0, y0, 0.5f, x1, y1, 0.5f, x0, y1, 0.5f));
    }
  return out;
}

std::vector<gpu::Triangle> test_scene() {
  std::vector<gpu::Triangle> t = test::random_triangles(3000, 11, 0.05f);
  for (const auto& v : grid_triangles(32)) t.push_back(v);
  for (const auto& v : test::sliver_triangles(300, 12)) t.push_back(v);
  for (const auto& v : test::coincident_triangles(20)) t.push_back(v);
  for (const auto& v : test::degenerate_triangles(30, 13)) t.push_back(v);
  return t;
}

gpu::Ray make_ray(float ox, float oy, float oz, float dx, float dy, float dz, float tmin = 0.0f,
                  float tmax = INFINITY) {
  return {ox, oy, oz, tmin, dx, dy, dz, tmax};
}

// Rays of every kind the path tracer casts and then some: through grid
// vertices and edges (watertightness), random, axis-aligned (zero direction
// components), from inside the scene, with tmin > 0 and finite tmax.
std::vector<gpu::Ray> test_rays() {
  std::vector<gpu::Ray> rays;
  test::SplitMix64 rng(99);
  for (std::uint32_t j = 0; j <= 32; ++j)
    for (std::uint32_t i = 0; i <= 32; ++i) {  // at grid vertices, then mid-edges
      const float x = static_cast<float>(i) / 32.0f, y = static_cast<float>(j) / 32.0f;
      rays.push_back(make_ray(0.3f, 0.6f, -1.0f, x - 0.3f, y - 0.6f, 1.5f));
      rays.push_back(make_ray(x + 1.0f / 64.0f, y, 2.0f, 0.0f, 0.0f, -1.0f));
    }
  for (int k = 0; k < 3000; ++k) {  // random origins around the scene, random directions
    const float ox = 2.0f * rng.unit() - 0.5f, oy = 2.0f * rng.unit() - 0.5f, oz = 2.0f * rng.unit() - 0.5f;
    float dx = rng.signed_unit(), dy = rng.signed_unit(), dz = rng.signed_unit();
    const float len = std::sqrt(dx * dx + dy * dy + dz * dz);
    if (len > 0.0f) dx /= len, dy /= len, dz /= len;
    rays.push_back(make_ray(ox, oy, oz, dx, dy, dz));
  }
  for (int k = 0; k < 300; ++k) {  // axis-aligned, both signs
    const float p = rng.unit(), q = rng.unit();
    const float s = (k & 1) ? 1.0f : -1.0f;
    const float o = (k & 1) ? -0.5f : 1.5f;
    switch (k % 3) {
      case 0: rays.push_back(make_ray(o, p, q, s, 0.0f, 0.0f)); break;
      case 1: rays.push_back(make_ray(p, o, q, 0.0f, s, 0.0f)); break;
      default: rays.push_back(make_ray(p, q, o, 0.0f, 0.0f, s)); break;
    }
  }
  for (int k = 0; k < 300; ++k) {  // bounded segments
    const float ox = rng.unit(), oy = rng.unit();
    rays.push_back(make_ray(ox, oy, -0.5f, 0.01f * rng.signed_unit(), 0.01f * rng.signed_unit(), 1.0f,
                            0.2f * rng.unit(), 0.5f + rng.unit()));
  }
  return rays;
}

struct TraceRun {
  std::vector<gpu::Hit> hits;
  std::vector<std::uint32_t> state;  // TraceGlobals + one TraceSlot
  const gpu::TraceSlot& slot() const {
    return *reinterpret_cast<const gpu::TraceSlot*>(state.data() + gpu::kTraceGlobalsWords);
  }
  std::uint32_t stack_overflows() const { return state[gpu::kGlobalsStackOverflowsWord]; }
};

bool same_bits(const gpu::Hit& a, const gpu::Hit& b) { return std::memcmp(&a, &b, sizeof(gpu::Hit)) == 0; }

class SlangKernel : public test::DeviceSuite<SlangKernel> {
 protected:

  static std::uint32_t fetch_threshold() {
    // As effective_fetch_threshold (trace_config.cpp): the paper's 20 of 32 lanes.
    return std::max(1u, (20u * context_->capabilities().subgroup_size + 16u) / 32u);
  }

  // Traces `rays` through `bvh` (its nodes in `format`) with the traversal
  // kernel `shader` in one dispatch of `workgroups` persistent workgroups, as
  // the separated kernels' stage 2 does for one launch (slot 0).
  static TraceRun trace(const std::string& shader, const TestBvh& test_bvh, const std::vector<gpu::Ray>& rays,
                        std::uint32_t stack_size, bool counters, std::uint32_t workgroups,
                        NodeFormat format = NodeFormat::kFull) {
    const DeviceBvh& bvh = test_bvh.build.bvh;
    const Buffer& nodes_buffer = test_bvh.nodes(format);
    const Pipeline& pipeline =
        pipelines_->get(traversal_desc(shader, bvh.arity, stack_size, counters, fetch_threshold(), format));
    const auto count = static_cast<std::uint32_t>(rays.size());
    Buffer ray_buffer(*context_, sizeof(gpu::Ray) * rays.size(), "rays");
    Buffer hit_buffer(*context_, sizeof(gpu::Hit) * rays.size(), "hits");
    Buffer paths(*context_, sizeof(gpu::PathState), "paths");
    Buffer image(*context_, 16, "image");
    const std::uint32_t state_words = gpu::kTraceGlobalsWords + gpu::kTraceSlotWords;
    Buffer state(*context_, 4 * state_words, "trace state");
    ray_buffer.upload(std::span<const gpu::Ray>(rays));
    std::vector<std::uint32_t> words(state_words, 0);
    words[gpu::kTraceGlobalsWords + gpu::kSlotRayCountWord] = count;  // slot 0
    state.upload(std::span<const std::uint32_t>(words));

    gpu::TracePush push{};
    push.spp = 1;
    push.bounces = 0;
    push.ray_regions = 1;
    push.hit_regions = 1;
    push.max_rays = count;
    push.dispatch_workgroups = workgroups;
    const VkDeviceAddress nodes = nodes_buffer.address(), triangles = bvh.triangles->address();
    push.nodes_address_lo = static_cast<std::uint32_t>(nodes);
    push.nodes_address_hi = static_cast<std::uint32_t>(nodes >> 32);
    push.triangles_address_lo = static_cast<std::uint32_t>(triangles);
    push.triangles_address_hi = static_cast<std::uint32_t>(triangles >> 32);

    Commands commands(*context_);
    commands.fill(hit_buffer, 0xFFFFFFFFu);  // NaN distances: a hit never written shows
    commands.barrier();
    // In binding order (layout.h's kBinding*), as gpu_tracer.cpp binds them.
    commands.dispatch(pipeline, {&nodes_buffer, &*bvh.triangles, &ray_buffer, &hit_buffer, &paths, &state, &image},
                      push, workgroups);
    commands.submit_and_wait(shader + " k=" + std::to_string(bvh.arity) + " " + to_string(format));
    return {hit_buffer.download_vector<gpu::Hit>(rays.size()), state.download_vector<std::uint32_t>(state_words)};
  }
};

TEST_F(SlangKernel, IsEmbeddedBesideTheGlslKernel) {
  EXPECT_TRUE(has_shader("trace/traverse"));
  EXPECT_TRUE(has_shader("trace/slang/traverse"));
  EXPECT_TRUE(has_shader("trace/traverse_clock"));
  EXPECT_TRUE(has_shader("trace/slang/traverse_clock"));
}

// The GLSL kernel's PipelineDesc with the Slang shader name: every arity and
// node layout, the paper's stack sizes, with and without counters, with and
// without the shader clock when the device has it.
TEST_F(SlangKernel, PipelinesBuildWithoutValidationMessages) {
  const std::uint32_t before = validation_message_count();
  std::vector<std::string> shaders{"trace/slang/traverse"};
  if (context_->capabilities().shader_device_clock) shaders.push_back("trace/slang/traverse_clock");
  for (const auto& shader : shaders)
    for (std::uint32_t arity : kArities)
      for (NodeFormat format : kNodeFormats)
        for (std::uint32_t stack : {64u, 96u})
          for (bool counters : {false, true}) {
            const Pipeline& p =
                pipelines_->get(traversal_desc(shader, arity, stack, counters, fetch_threshold(), format));
            EXPECT_NE(p.pipeline, VK_NULL_HANDLE) << shader << " k=" << arity << " " << to_string(format);
          }
  EXPECT_EQ(validation_message_count(), before);
}

// One persistent workgroup makes the lanes' ray order, and so every
// traversal decision, deterministic on a CPU driver: the Slang kernel must
// then agree with the GLSL kernel exactly, hits and event counters alike, for
// every arity and node layout.
TEST_F(SlangKernel, SameHitsAndCountersAsGlslForEveryArityAndLayout) {
  const auto triangles = test_scene();
  const auto rays = test_rays();
  const std::uint32_t before = validation_message_count();
  for (std::uint32_t arity : kArities)
    for (NodeFormat format : kNodeFormats) {
      const TestBvh bvh = build_test_bvh(*context_, *pipelines_, triangles, arity, format);
      const std::string k = "k=" + std::to_string(arity) + " " + to_string(format);
      const TraceRun glsl = trace("trace/traverse", bvh, rays, 64, /*counters=*/true, 1, format);
      const TraceRun slang = trace("trace/slang/traverse", bvh, rays, 64, /*counters=*/true, 1, format);
      ASSERT_EQ(glsl.slot().finished, rays.size()) << k;
      ASSERT_EQ(slang.slot().finished, rays.size()) << k;
      EXPECT_EQ(glsl.stack_overflows(), 0u) << k;
      EXPECT_EQ(slang.stack_overflows(), 0u) << k;
      std::size_t hit_count = 0, differ = 0;
      for (std::size_t i = 0; i < rays.size(); ++i) {
        if (glsl.hits[i].triangle != gpu::kInvalidIndex) ++hit_count;
        if (!same_bits(glsl.hits[i], slang.hits[i]) && differ++ < 5)
          ADD_FAILURE() << k << " ray " << i << ": glsl t=" << glsl.hits[i].t << " tri=" << glsl.hits[i].triangle
                        << ", slang t=" << slang.hits[i].t << " tri=" << slang.hits[i].triangle;
      }
      EXPECT_EQ(differ, 0u) << k;
      EXPECT_GT(hit_count, rays.size() / 4) << k << ": the rays should mostly hit";
      EXPECT_EQ(slang.slot().nodes_visited.lo, glsl.slot().nodes_visited.lo) << k;
      EXPECT_EQ(slang.slot().boxes_tested.lo, glsl.slot().boxes_tested.lo) << k;
      EXPECT_EQ(slang.slot().triangles_tested.lo, glsl.slot().triangles_tested.lo) << k;
      EXPECT_GT(slang.slot().nodes_visited.lo, 0u) << k;
    }
  EXPECT_EQ(validation_message_count(), before);
}

// With many workgroups the lanes' ray order varies, and with it which of two
// triangles at exactly the same distance is kept; the distances still agree
// bit for bit and every ray finishes.
TEST_F(SlangKernel, SameDistancesAsGlslWithManyWorkgroups) {
  const auto triangles = test_scene();
  const auto rays = test_rays();
  const TestBvh bvh = build_test_bvh(*context_, *pipelines_, triangles, 4, NodeFormat::kFull);
  const TraceRun glsl = trace("trace/traverse", bvh, rays, 64, false, 16);
  const TraceRun slang = trace("trace/slang/traverse", bvh, rays, 96, false, 16);
  ASSERT_EQ(slang.slot().finished, rays.size());
  std::size_t differ = 0;
  for (std::size_t i = 0; i < rays.size(); ++i) {
    const bool same_t = std::memcmp(&glsl.hits[i].t, &slang.hits[i].t, 4) == 0;
    const bool same_miss = (glsl.hits[i].triangle == gpu::kInvalidIndex) == (slang.hits[i].triangle == gpu::kInvalidIndex);
    if (!(same_t && same_miss) && differ++ < 5)
      ADD_FAILURE() << "ray " << i << ": glsl t=" << glsl.hits[i].t << ", slang t=" << slang.hits[i].t;
  }
  EXPECT_EQ(differ, 0u);
}

// A subgroup's first batch is static (trace/ray_pool.glsl): launched so that
// the workgroups' ranges cover every ray, and three workgroups beyond, no
// subgroup fetches from the pool (its counter stays 0), every workgroup whose
// range holds rays takes part and the three do not; with one workgroup the
// pool deals the rest. The same in both languages, with one workgroup's
// distances.
TEST_F(SlangKernel, StaticFirstBatchesLeaveThePoolUntouchedWhenTheyCoverTheLaunch) {
  const auto triangles = test_scene();
  const auto rays = test_rays();
  const TestBvh bvh = build_test_bvh(*context_, *pipelines_, triangles, 4, NodeFormat::kFull);
  const TraceConfig defaults;  // traversal_desc's workgroup
  const std::uint32_t invocations = defaults.workgroup.x * defaults.workgroup.y;
  const auto count = static_cast<std::uint32_t>(rays.size());
  const std::uint32_t covering = (count + invocations - 1) / invocations;
  ASSERT_GT(covering, 1u);
  for (const char* shader : {"trace/traverse", "trace/slang/traverse"}) {
    const TraceRun one = trace(shader, bvh, rays, 64, false, 1);
    EXPECT_EQ(one.slot().finished, count) << shader;
    EXPECT_GE(one.slot().next_ray, count - invocations) << shader;
    EXPECT_EQ(one.slot().participating_workgroups, 1u) << shader;
    const TraceRun over = trace(shader, bvh, rays, 64, false, covering + 3);
    EXPECT_EQ(over.slot().finished, count) << shader;
    EXPECT_EQ(over.slot().next_ray, 0u) << shader;
    EXPECT_EQ(over.slot().participating_workgroups, covering) << shader;
    EXPECT_GE(over.slot().participating_subgroups, covering) << shader;
    std::size_t differ = 0;
    for (std::size_t i = 0; i < rays.size(); ++i) {
      const bool same_t = std::memcmp(&one.hits[i].t, &over.hits[i].t, 4) == 0;
      const bool same_miss = (one.hits[i].triangle == gpu::kInvalidIndex) == (over.hits[i].triangle == gpu::kInvalidIndex);
      if (!(same_t && same_miss) && differ++ < 5)
        ADD_FAILURE() << shader << " ray " << i << ": one workgroup t=" << one.hits[i].t << ", over-launched t=" << over.hits[i].t;
    }
    EXPECT_EQ(differ, 0u) << shader;
  }
}

// STACK_SIZE is a specialization constant in both kernels: a stack too small
// for the tree overflows the same rays in both (deterministic, one workgroup).
TEST_F(SlangKernel, StackSizeIsASpecializationConstant) {
  const auto triangles = test::random_triangles(20000, 21, 0.05f);
  const auto rays = test_rays();
  const TestBvh bvh = build_test_bvh(*context_, *pipelines_, triangles, 2, NodeFormat::kFull);
  const TraceRun glsl = trace("trace/traverse", bvh, rays, 2, false, 1);
  const TraceRun slang = trace("trace/slang/traverse", bvh, rays, 2, false, 1);
  EXPECT_GT(glsl.stack_overflows(), 0u);
  EXPECT_EQ(slang.stack_overflows(), glsl.stack_overflows());
  EXPECT_EQ(slang.slot().finished, rays.size());
  const TraceRun roomy = trace("trace/slang/traverse", bvh, rays, 96, false, 1);
  EXPECT_EQ(roomy.stack_overflows(), 0u);
}

// The clock variant traces the same and records a launch interval.
TEST_F(SlangKernel, ClockVariantSameHitsAndRecordsTheLaunch) {
  if (!context_->capabilities().shader_device_clock) GTEST_SKIP() << "no device shader clock";
  const auto triangles = test_scene();
  const auto rays = test_rays();
  const TestBvh bvh = build_test_bvh(*context_, *pipelines_, triangles, 4, NodeFormat::kFull);
  const TraceRun glsl = trace("trace/traverse_clock", bvh, rays, 64, false, 1);
  const TraceRun slang = trace("trace/slang/traverse_clock", bvh, rays, 64, false, 1);
  ASSERT_EQ(slang.slot().finished, rays.size());
  std::size_t differ = 0;
  for (std::size_t i = 0; i < rays.size(); ++i) differ += same_bits(glsl.hits[i], slang.hits[i]) ? 0 : 1;
  EXPECT_EQ(differ, 0u);
  EXPECT_NE(slang.slot().clock_base, 0u);
  EXPECT_NE(slang.slot().clock_start_inv, 0u);
  EXPECT_GE(slang.slot().clock_end, ~slang.slot().clock_start_inv);
}

Mesh mesh_of(std::vector<gpu::Triangle> triangles) {
  Mesh mesh;
  mesh.bounds = {INFINITY, INFINITY, INFINITY, -INFINITY, -INFINITY, -INFINITY};
  for (const gpu::Triangle& t : triangles)
    for (const float* v : {&t.v0x, &t.v1x, &t.v2x}) {
      mesh.bounds.min_x = std::min(mesh.bounds.min_x, v[0]), mesh.bounds.max_x = std::max(mesh.bounds.max_x, v[0]);
      mesh.bounds.min_y = std::min(mesh.bounds.min_y, v[1]), mesh.bounds.max_y = std::max(mesh.bounds.max_y, v[1]);
      mesh.bounds.min_z = std::min(mesh.bounds.min_z, v[2]), mesh.bounds.max_z = std::max(mesh.bounds.max_z, v[2]);
    }
  mesh.triangles = std::move(triangles);
  return mesh;
}

// The timed kernels speculate (a lane that found a leaf keeps traversing
// while others in its subgroup still do), and that is where the languages
// could part: where they cull, how the stack holds entries. With
// test_count_speculation the counting kernels traverse exactly as the timed
// ones, and one persistent workgroup (--persistent-workgroups 1) makes the
// lanes' ray order deterministic on a CPU driver: the twins must then count
// the same nodes, boxes and triangles, for every arity, node layout, stack
// entry and kernel mode, on three scenes. In every launch of the single
// kernel, whose one workgroup also shades; in the separated kernels' primary
// launch only, since their shade stage runs on all driver threads and
// compacts the next bounce's rays in an order that varies from render to
// render (and with it which rays speculate together).
TEST_F(SlangKernel, SameSpeculativeCountersAsGlslInEveryConfiguration) {
  const View view{"v", {0.5f, 0.55f, -1.2f}, {0.5f, 0.5f, 0.5f}, {0, 1, 0}, 55.0f};
  std::vector<gpu::Triangle> grid = grid_triangles(16);
  for (const auto& t : test::random_triangles(400, 31, 0.08f)) grid.push_back(t);
  const std::vector<std::pair<std::string, Mesh>> scenes{
      {"mixed", mesh_of(test_scene())},
      {"grid_and_clutter", mesh_of(grid)},
      {"slivers", mesh_of(test::sliver_triangles(1500, 41))}};
  const std::uint32_t before = validation_message_count();
  for (const auto& [scene, mesh] : scenes)
    for (std::uint32_t arity : kArities) {
      BuildConfig build;
      build.arity = arity;
      const TraceBvh bvh = build_trace_bvh(*context_, *pipelines_, mesh, build, {.quantized = true, .encoders = {}});
      for (NodeFormat nodes : kNodeFormats)
        for (StackEntry entry : {StackEntry::kNode, StackEntry::kNodeDistance})
          for (KernelMode kernel : {KernelMode::kSeparated, KernelMode::kSingle}) {
            const std::string k = scene + " k=" + std::to_string(arity) + " " + to_string(nodes) + " " +
                                  to_string(entry) + " " + to_string(kernel);
            TraceConfig config;
            config.kernel = kernel;
            config.nodes = nodes;
            config.stack_entry = entry;
            config.stack_size = 64;
            config.resolution = {24, 16};
            config.spp = 1;
            config.bounces = 2;
            config.counters = true;
            config.test_count_speculation = true;
            config.persistent_workgroups = 1;
            std::vector<RenderResult> results;
            for (const char* language : {"glsl", "slang"}) {
              config.language = language;
              GpuTracer tracer(*context_, *pipelines_, bvh.nodes(config), bvh.triangles(config), arity,
                               ray_offset_for(mesh), config);
              results.push_back(tracer.render(view));
            }
            const RenderResult &glsl = results[0], &slang = results[1];
            ASSERT_EQ(glsl.launches.size(), slang.launches.size()) << k;
            EXPECT_GT(glsl.launches[0].nodes_visited, 0u) << k;
            EXPECT_EQ(glsl.stack_overflows, 0u) << k;
            const std::size_t compared = kernel == KernelMode::kSingle ? glsl.launches.size() : 1;
            for (std::size_t l = 0; l < compared; ++l) {
              const LaunchResult &g = glsl.launches[l], &s = slang.launches[l];
              EXPECT_EQ(s.rays, g.rays) << k << " launch " << l;
              EXPECT_EQ(s.nodes_visited, g.nodes_visited) << k << " launch " << l;
              EXPECT_EQ(s.boxes_tested, g.boxes_tested) << k << " launch " << l;
              EXPECT_EQ(s.triangles_tested, g.triangles_tested) << k << " launch " << l;
            }
            EXPECT_EQ(slang.image, glsl.image) << k;
          }
    }
  EXPECT_EQ(validation_message_count(), before);
}

}  // namespace
}  // namespace wbvh
