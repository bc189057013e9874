#include "trace/gpu_tracer.h"

#include <gtest/gtest.h>

#include <cmath>

#include "../../tests/device_suite.h"
#include "../../tests/procedural_meshes.h"
#include "common/error.h"
#include "trace/embree_scene.h"
#include "trace/embree_tracer.h"
#include "trace/trace_bvh.h"
#include "trace/verify.h"

namespace wbvh {
namespace {

// A 20 x 20 square in the plane z = 0 and, optionally, `layers` more behind it.
Mesh squares(int layers) {
  Mesh mesh;
  for (int k = 0; k <= layers; ++k) {
    const float z = -0.1f * k;
    mesh.triangles.push_back({-10, -10, z, 10, -10, z, 10, 10, z});
    mesh.triangles.push_back({-10, -10, z, 10, 10, z, -10, 10, z});
  }
  mesh.bounds = {-10, -10, -0.1f * layers, 10, 10, 0};
  return mesh;
}

const View kView{"v", {0, 0, 5}, {0, 0, 0}, {0, 1, 0}, 60.0f};

class GpuTracerTest : public ::testing::Test {
 protected:
  Context context{{/*validate=*/true, "", test::kFenceTimeoutS}};
  PipelineCache pipelines{context};
};

TEST_F(GpuTracerTest, PrimaryHitsAreAnalyticAndBouncesLeaveThePlane) {
  const Mesh mesh = squares(0);
  for (std::uint32_t arity : {2u, 8u}) {
    BuildConfig build;
    build.arity = arity;
    const TraceBvh bvh = build_trace_bvh(context, pipelines, mesh, build,
                                         {.quantized = true, .encoders = arity == 8 ? std::set<std::string>{"cwbvh"}
                                                                       : std::set<std::string>{}});
    using K = KernelMode;
    using N = NodeFormat;
    for (const auto& [kernel, nodes, traversal] :
         {std::tuple{K::kSeparated, N::kFull, "sorting_network"}, {K::kSingle, N::kFull, "sorting_network"},
          {K::kSeparated, N::kQuantized, "sorting_network"}, {K::kSingle, N::kQuantized, "sorting_network"},
          {K::kSeparated, N::kFull, "shared_stack"}, {K::kSingle, N::kQuantized, "shared_stack"},
          {K::kSeparated, N::kFull, "cwbvh"}, {K::kSingle, N::kFull, "cwbvh"}}) {
      if (std::string(traversal) == "cwbvh" && arity != 8) continue;
      SCOPED_TRACE(to_string(kernel) + " kernel, " + to_string(nodes) + " nodes, " + traversal + ", arity " +
                   std::to_string(arity));
      TraceConfig config;
      config.kernel = kernel;
      config.nodes = nodes;
      config.traversal = traversal;
      config.resolution = {16, 12};
      config.spp = 2;
      config.bounces = 1;
      config.record = true;
      config.workgroup = {8, 4};
      GpuTracer tracer(context, pipelines, bvh.nodes(config), bvh.triangles(config), arity, ray_offset_for(mesh),
                       config);
      const RenderResult r = tracer.render(kView);
      ASSERT_EQ(r.launches.size(), 4u);
      for (std::uint32_t slot : {0u, 2u}) {  // primary launches of both samples
        ASSERT_EQ(r.launches[slot].rays, 16u * 12u);
        EXPECT_EQ(r.launches[slot].finished, r.launches[slot].rays);
        for (std::size_t i = 0; i < r.rays[slot].size(); ++i) {
          const gpu::Ray& ray = r.rays[slot][i];
          ASSERT_NE(r.hits[slot][i].triangle, gpu::kInvalidIndex) << "ray " << i;
          EXPECT_NEAR(r.hits[slot][i].t, 5.0f / -ray.dz, 1e-5f * 5.0f / -ray.dz);
        }
        // Every bounce leaves the plane upwards and escapes to the sky.
        const std::uint32_t bounce = slot + 1;
        EXPECT_EQ(r.launches[bounce].rays, 16u * 12u);
        for (const gpu::Hit& h : r.hits[bounce]) EXPECT_EQ(h.triangle, gpu::kInvalidIndex);
        for (const gpu::Ray& ray : r.rays[bounce]) EXPECT_GT(ray.dz, 0.0f);
      }
      EXPECT_EQ(r.stack_overflows, 0u);
      // The single kernel's work went to the workgroups discovery admitted.
      const std::optional<OccupancyDiscovery>& discovery = tracer.dispatch().discovery;
      ASSERT_EQ(discovery.has_value(), kernel == KernelMode::kSingle);
      if (discovery) {
        EXPECT_EQ(discovery->renders, 1u);
        EXPECT_GE(discovery->fewest, 1u);
        EXPECT_LE(discovery->most, tracer.dispatch().workgroups);
      }
      // Lit by the sky after one bounce off an albedo-0.7 plane: 0.7 * sky, at most 0.7.
      for (float v : r.image) {
        EXPECT_GT(v, 0.3f);
        EXPECT_LE(v, kAlbedo + 1e-5f);
      }
      if (context.capabilities().shader_device_clock) {
        ASSERT_TRUE(r.launches[0].clock_ms.has_value());
        EXPECT_GT(*r.launches[0].clock_ms, 0.0);
        EXPECT_LT(*r.launches[0].clock_ms, 10000.0);
      }
    }
  }
  EXPECT_EQ(validation_message_count(), 0u);
}

TEST_F(GpuTracerTest, StackOverflowIsCounted) {
  const Mesh mesh = squares(63);
  BuildConfig build;
  build.arity = 2;
  build.max_leaf_size = 1;
  const TraceBvh bvh = build_trace_bvh(context, pipelines, mesh, build, {});
  TraceConfig config;
  config.resolution = {8, 8};
  config.spp = 1;
  config.bounces = 0;
  for (std::uint32_t stack : {1u, 64u}) {
    config.stack_size = stack;
    GpuTracer tracer(context, pipelines, *bvh.build.bvh.nodes, *bvh.build.bvh.triangles, 2, ray_offset_for(mesh),
                     config);
    const RenderResult r = tracer.render(kView);
    EXPECT_EQ(r.launches[0].finished, 64u);
    if (stack == 1)
      EXPECT_GT(r.stack_overflows, 0u);
    else
      EXPECT_EQ(r.stack_overflows, 0u);
  }
}

TEST_F(GpuTracerTest, EmbreeBackendRendersTheSameImage) {
  const Mesh mesh = squares(0);
  const TraceBvh bvh = build_trace_bvh(context, pipelines, mesh, {}, {});
  TraceConfig config;
  config.resolution = {8, 8};
  config.spp = 3;
  config.bounces = 2;
  GpuTracer gpu(context, pipelines, *bvh.build.bvh.nodes, *bvh.build.bvh.triangles, 4, ray_offset_for(mesh), config);
  const EmbreeScene scene(mesh.triangles, 1);
  const EmbreeTracer embree(scene, mesh.triangles, ray_offset_for(mesh), config);
  const RenderResult a = gpu.render(kView), b = embree.render(kView);
  ASSERT_EQ(a.image.size(), b.image.size());
  for (std::size_t i = 0; i < a.image.size(); ++i) EXPECT_NEAR(a.image[i], b.image[i], 1e-4f) << i;
  for (std::size_t l = 0; l < a.launches.size(); ++l) EXPECT_EQ(a.launches[l].rays, b.launches[l].rays) << l;
}

TEST_F(GpuTracerTest, RefusesWorkgroupsTheDeviceCannotRun) {
  const Mesh mesh = squares(0);
  const TraceBvh bvh = build_trace_bvh(context, pipelines, mesh, {}, {});
  TraceConfig config;
  config.workgroup = {context.properties().limits.maxComputeWorkGroupInvocations + 1, 1};
  try {
    GpuTracer tracer(context, pipelines, *bvh.build.bvh.nodes, *bvh.build.bvh.triangles, 4, 0.0f, config);
    FAIL() << "accepted an impossible workgroup";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ExitCode::kUnsupported);
  }
}

// Random triangles seen from inside their cloud: every primary and secondary
// hit of the CWBVH traversal is Embree's on the same rays, in both kernel
// modes, with the counting kernel too (it does not speculate).
TEST_F(GpuTracerTest, CwbvhHitsAreEmbreesOnTheSameRays) {
  Mesh mesh;
  mesh.triangles = test::random_triangles(20000, 23);
  mesh.bounds = {mesh.triangles[0].v0x, mesh.triangles[0].v0y, mesh.triangles[0].v0z,
                 mesh.triangles[0].v0x, mesh.triangles[0].v0y, mesh.triangles[0].v0z};
  for (const gpu::Triangle& t : mesh.triangles)
    for (const float* v = &t.v0x; v < &t.v0x + 9; v += 3) {
      mesh.bounds = {std::min(mesh.bounds.min_x, v[0]), std::min(mesh.bounds.min_y, v[1]),
                     std::min(mesh.bounds.min_z, v[2]), std::max(mesh.bounds.max_x, v[0]),
                     std::max(mesh.bounds.max_y, v[1]), std::max(mesh.bounds.max_z, v[2])};
    }
  BuildConfig build;
  build.arity = 8;
  const TraceBvh bvh = build_trace_bvh(context, pipelines, mesh, build, {.encoders = {"cwbvh"}});
  const EmbreeScene embree(mesh.triangles, 1);
  const View view{"inside", {0.1f, 0.1f, 0.1f}, {0.9f, 0.8f, 0.9f}, {0, 1, 0}, 80.0f};
  for (const KernelMode kernel : {KernelMode::kSeparated, KernelMode::kSingle})
    for (const bool counters : {false, true}) {
      SCOPED_TRACE(to_string(kernel) + (counters ? " kernel, counting" : " kernel"));
      TraceConfig config;
      config.traversal = "cwbvh";
      config.kernel = kernel;
      config.counters = counters;
      config.resolution = {24, 16};
      config.spp = 1;
      config.bounces = 2;
      config.record = true;
      GpuTracer tracer(context, pipelines, bvh.nodes(config), bvh.triangles(config), 8, ray_offset_for(mesh), config);
      const RenderResult r = tracer.render(view);
      EXPECT_EQ(r.stack_overflows, 0u);
      std::uint64_t hits = 0;
      for (std::size_t slot = 0; slot < r.rays.size(); ++slot) {
        std::vector<RTCRayHit> reference = EmbreeScene::to_embree(r.rays[slot]);
        embree.intersect(reference, false);
        const HitAgreement a =
            compare_hits(r.rays[slot], r.hits[slot], reference, bvh.triangle_ids(config), 1e-4, "launch");
        EXPECT_EQ(a.disagreements, 0u) << a.first_disagreement;
        for (const gpu::Hit& h : r.hits[slot]) hits += h.triangle != gpu::kInvalidIndex;
      }
      EXPECT_GT(hits, 24u * 16u / 2u);  // most rays hit something: the test means something
    }
  EXPECT_EQ(validation_message_count(), 0u);
}

// The CWBVH is 8-wide and its traversal GLSL only (Slang: exit 3).
TEST_F(GpuTracerTest, CwbvhRefusesOtherAritiesAndSlang) {
  const Mesh mesh = squares(0);
  const TraceBvh bvh = build_trace_bvh(context, pipelines, mesh, {}, {});
  TraceConfig config;
  config.traversal = "cwbvh";
  try {
    GpuTracer tracer(context, pipelines, *bvh.build.bvh.nodes, *bvh.build.bvh.triangles, 4, 0.0f, config);
    FAIL() << "accepted arity 4";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("--arity 4"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("--traversal cwbvh"), std::string::npos) << e.what();
  }
  config.language = "slang";
  try {
    GpuTracer tracer(context, pipelines, *bvh.build.bvh.nodes, *bvh.build.bvh.triangles, 8, 0.0f, config);
    FAIL() << "accepted slang";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ExitCode::kUnsupported);
  }
}

}  // namespace
}  // namespace wbvh
