#include "trace/embree_scene.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "common/error.h"

namespace wbvh {
namespace {

const gpu::Triangle kUnit{-1, -1, -5, 1, -1, -5, 0, 1, -5};

// The exit code and message of what `make` throws.
template <class Make>
Error error_of(Make make) {
  try {
    make();
  } catch (const Error& e) {
    return e;
  }
  ADD_FAILURE() << "no error";
  return Error("");
}

TEST(EmbreeScene, RefusesCoordinatesBeyondItsRayLimit) {
  const float too_far = std::nextafter(EmbreeScene::kMaxCoordinate, 1e30f);
  const std::vector<gpu::Triangle> triangles{kUnit, {0, 0, 0, 1, 0, 0, 0, -too_far, 0}};
  const Error e = error_of([&] { EmbreeScene scene(triangles, 1); });
  EXPECT_EQ(e.code(), ExitCode::kUnsupported);
  EXPECT_NE(std::string(e.what()).find("triangle 1 has coordinate -1.84400016e+18, beyond the +-1.844e+18"), std::string::npos) << e.what();
}

TEST(EmbreeScene, TracesUpToItsRayLimit) {
  const float limit = EmbreeScene::kMaxCoordinate;
  const std::vector<gpu::Triangle> triangles{kUnit, {limit, 0, 0, limit, 1, 0, limit, 0, 1}};
  const EmbreeScene scene(triangles, 1);
  std::vector<RTCRayHit> rays = EmbreeScene::to_embree(std::vector<gpu::Ray>{{limit, 0, 10, 0, 0, 0, -1, 1e30f},
                                                                             {0, 0, 10, 0, 0, 0, -1, 1e30f}});
  scene.intersect(rays, false);
  EXPECT_EQ(EmbreeScene::hit_of(rays[1]).triangle, 0u);
  EXPECT_FLOAT_EQ(EmbreeScene::hit_of(rays[1]).t, 15.0f);
}

TEST(EmbreeScene, RefusesRaysBeyondItsLimit) {
  const std::vector<gpu::Triangle> triangles{kUnit};
  const EmbreeScene scene(triangles, 1);
  std::vector<RTCRayHit> rays = EmbreeScene::to_embree(std::vector<gpu::Ray>{{0, 0, 10, 0, 0, 0, -1, 1e30f},
                                                                             {0, 1e30f, 10, 0, 0, 0, -1, 1e30f}});
  const Error e = error_of([&] { scene.intersect(rays, false); });
  EXPECT_EQ(e.code(), ExitCode::kUnsupported);
  EXPECT_NE(std::string(e.what()).find("ray 1 (origin 0 1.00000002e+30 10"), std::string::npos) << e.what();
}

}  // namespace
}  // namespace wbvh
