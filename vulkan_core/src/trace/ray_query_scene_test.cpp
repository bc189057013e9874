#include "trace/ray_query_scene.h"

#include <gtest/gtest.h>

#include "../../tests/device_suite.h"
#include "common/error.h"
#include "scene/mesh.h"
#include "trace/embree_scene.h"
#include "trace/embree_tracer.h"
#include "trace/gpu_tracer.h"
#include "trace/trace_bvh.h"

namespace wbvh {
namespace {

// `layers` + 1 squares 20 x 20 at z = -0.1 k, the nearest (z = 0) listed
// last: its triangles are 2 * layers and 2 * layers + 1 in mesh order.
Mesh stacked_squares(int layers) {
  Mesh mesh;
  for (int k = layers; k >= 0; --k) {
    const float z = -0.1f * k;
    mesh.triangles.push_back({-10, -10, z, 10, -10, z, 10, 10, z});
    mesh.triangles.push_back({-10, -10, z, 10, 10, z, -10, 10, z});
  }
  mesh.bounds = {-10, -10, -0.1f * layers, 10, 10, 0};
  return mesh;
}

const View kView{"v", {0, 0, 5}, {0, 0, 0}, {0, 1, 0}, 60.0f};

class RayQuerySceneTest : public ::testing::Test {
 protected:
  Context context{{/*validate=*/true, "", test::kFenceTimeoutS, /*ray_query=*/true}};
  PipelineCache pipelines{context};
};

TEST_F(RayQuerySceneTest, BuildsACompactedBlasUnderOneInstance) {
  const Mesh mesh = stacked_squares(3);
  const RayQueryScene scene(context, mesh.triangles);
  const RayQueryMemory& m = scene.memory();
  EXPECT_GT(m.blas_bytes, 0u);
  EXPECT_GT(m.blas_compacted_bytes, 0u);
  EXPECT_LE(m.blas_compacted_bytes, m.blas_bytes);
  EXPECT_GT(m.tlas_bytes, 0u);
  EXPECT_EQ(m.vertex_bytes, mesh.triangles.size() * sizeof(gpu::Triangle));
  EXPECT_EQ(scene.triangles().bytes(), m.vertex_bytes);
  EXPECT_NE(scene.tlas_address(), 0u);
  double sum = 0;
  for (const char* stage : {"blas", "compact", "tlas"}) {
    ASSERT_TRUE(scene.stage_ms().count(stage)) << stage;
    EXPECT_GE(scene.stage_ms().at(stage), 0.0) << stage;
    sum += scene.stage_ms().at(stage);
  }
  EXPECT_DOUBLE_EQ(scene.stage_ms().at("total"), sum);
  EXPECT_EQ(validation_message_count(), 0u);
}

TEST_F(RayQuerySceneTest, TimedBuildKeepsEveryWarmSample) {
  const Mesh mesh = stacked_squares(1);
  const TimedRayQueryBuild built = build_ray_query_timed(context, mesh.triangles, 2);
  ASSERT_TRUE(built.scene);
  EXPECT_GT(built.timing.cold_host_ms, 0.0);
  EXPECT_EQ(built.timing.host_samples_ms.size(), 2u);
  for (const char* stage : {"blas", "compact", "tlas", "total"}) {
    EXPECT_EQ(built.timing.stage_samples_ms.at(stage).size(), 2u) << stage;
    EXPECT_TRUE(built.stage_ms.count(stage)) << stage;
  }
}

// Primary hits are the nearest square at the analytic distance, named in
// the mesh's own order; bounces leave it upwards; the image is Embree's.
TEST_F(RayQuerySceneTest, HitsNameTheMeshsTrianglesInBothKernelModes) {
  const int layers = 3;
  const Mesh mesh = stacked_squares(layers);
  const RayQueryScene scene(context, mesh.triangles);
  const EmbreeScene embree_scene(mesh.triangles, 1);
  for (KernelMode kernel : {KernelMode::kSeparated, KernelMode::kSingle}) {
    SCOPED_TRACE(to_string(kernel) + " kernel");
    TraceConfig config;
    config.kernel = kernel;
    config.resolution = {16, 12};
    config.spp = 2;
    config.bounces = 1;
    config.workgroup = {8, 4};
    config.record = true;
    GpuTracer tracer(context, pipelines, scene, ray_offset_for(mesh), config);
    const RenderResult r = tracer.render(kView);
    ASSERT_EQ(r.launches.size(), 4u);
    for (std::uint32_t slot : {0u, 2u}) {
      ASSERT_EQ(r.launches[slot].rays, 16u * 12u);
      EXPECT_EQ(r.launches[slot].finished, r.launches[slot].rays);
      for (std::size_t i = 0; i < r.rays[slot].size(); ++i) {
        const gpu::Ray& ray = r.rays[slot][i];
        const std::uint32_t triangle = r.hits[slot][i].triangle;
        EXPECT_TRUE(triangle == 2 * layers || triangle == 2 * layers + 1) << "ray " << i << ": " << triangle;
        EXPECT_NEAR(r.hits[slot][i].t, 5.0f / -ray.dz, 1e-5f * 5.0f / -ray.dz);
      }
      for (const gpu::Hit& h : r.hits[slot + 1]) EXPECT_EQ(h.triangle, gpu::kInvalidIndex);
      for (const gpu::Ray& ray : r.rays[slot + 1]) EXPECT_GT(ray.dz, 0.0f);
    }
    const EmbreeTracer embree(embree_scene, mesh.triangles, ray_offset_for(mesh), config);
    const RenderResult reference = embree.render(kView);
    ASSERT_EQ(r.image.size(), reference.image.size());
    for (std::size_t i = 0; i < r.image.size(); ++i) EXPECT_NEAR(r.image[i], reference.image[i], 1e-4f) << i;
  }
  EXPECT_EQ(validation_message_count(), 0u);
}

TEST_F(RayQuerySceneTest, RefusesSlangKernels) {
  const Mesh mesh = stacked_squares(0);
  const RayQueryScene scene(context, mesh.triangles);
  TraceConfig config;
  config.language = "slang";
  EXPECT_THROW(GpuTracer(context, pipelines, scene, 0.0f, config), Error);
}

// Runs that do not ask for ray queries create their device as before.
TEST(RayQueryContext, OnlyEnabledWhenAsked) {
  const Context plain{{false, "", test::kFenceTimeoutS}};
  EXPECT_FALSE(plain.capabilities().ray_query);
  const Mesh mesh = stacked_squares(0);
  EXPECT_THROW(RayQueryScene(plain, mesh.triangles), Error);
  const Context asked{{false, "", test::kFenceTimeoutS, /*ray_query=*/true}};
  EXPECT_TRUE(asked.capabilities().ray_query);  // lavapipe (Mesa 25) has it
  EXPECT_EQ(missing_for_ray_query(asked.physical_device()), "");
}

}  // namespace
}  // namespace wbvh
