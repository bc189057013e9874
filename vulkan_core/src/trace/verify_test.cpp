#include "trace/verify.h"

#include <gtest/gtest.h>

#include <array>
#include <vector>

namespace wbvh {
namespace {

// A hit (or miss) at distance t on a triangle facing the ray (normal ng).
RTCRayHit embree_hit(float t, unsigned prim, std::array<float, 3> ng = {0, 0, 1}) {
  RTCRayHit h{};
  h.ray.tfar = t;
  h.hit.geomID = prim == RTC_INVALID_GEOMETRY_ID ? RTC_INVALID_GEOMETRY_ID : 0;
  h.hit.primID = prim;
  h.hit.Ng_x = ng[0], h.hit.Ng_y = ng[1], h.hit.Ng_z = ng[2];
  return h;
}

TEST(Verify, CountsDisagreementsAndTies) {
  // Device triangle ids are reordered: device 0 is original 2, 1 is 0, 2 is 1.
  const std::vector<std::uint32_t> ids{2, 0, 1};
  const std::vector<gpu::Ray> rays(6, gpu::Ray{0, 0, 0, 0, 0, 0, -1, 1e30f});
  const std::vector<gpu::Hit> device{{1.0f, 0}, {2.0f, 1}, {3.0f, 2}, {4.0f, gpu::kInvalidIndex},
                                     {5.0f, 0}, {6.0f, gpu::kInvalidIndex}};
  const std::vector<RTCRayHit> reference{embree_hit(1.00005f, 2),                 // agrees, 5e-5 apart
                                         embree_hit(2.0f, 1),                     // same t, other triangle: a tie
                                         embree_hit(3.01f, 1),                    // too far apart
                                         embree_hit(4.0f, RTC_INVALID_GEOMETRY_ID),  // both miss
                                         embree_hit(5.0f, RTC_INVALID_GEOMETRY_ID),  // hit vs miss
                                         embree_hit(1.0f, 0)};                    // miss vs hit
  const HitAgreement a = compare_hits(rays, device, reference, ids, 1e-4, "test");
  EXPECT_EQ(a.rays, 6u);
  EXPECT_EQ(a.disagreements, 3u);
  EXPECT_EQ(a.id_ties, 1u);
  EXPECT_NEAR(a.max_relative_error, 5e-5, 1e-6);
  EXPECT_NE(a.first_disagreement.find("test ray 2"), std::string::npos) << a.first_disagreement;
  EXPECT_DOUBLE_EQ(a.disagreement_fraction(), 0.5);
  HitAgreement sum;
  sum.add(a);
  sum.add(a);
  EXPECT_EQ(sum.rays, 12u);
  EXPECT_EQ(sum.first_disagreement, a.first_disagreement);
}

// A ray from near the world origin, 4 mm above a tilted 2 km triangle
// ((-1000, -10, 1000), (1000, 3, 1000), (7, 0.5, -1000)): both tracers' t
// carry the rounding of coordinates of magnitude ~1.5 (1e-6 apart, 2.4e-4
// relative at t = 4 mm), as `wbvh verify` found on lavapipe.
const gpu::Ray kNearGround{0.100000001f, -1.51975f, 0.200000003f, 0, 0.585531414f, -0.676236987f, 0.447053164f, 1e30f};
const std::array<float, 3> kGroundNormal{-26000, 4000000, 7909};
const std::vector<std::uint32_t> kOneTriangle{0};

TEST(Verify, RoundingAtTheHitsScaleAgrees) {
  const std::vector<gpu::Hit> device{{0.0040424997f, 0}};
  const std::vector<RTCRayHit> reference{embree_hit(0.00404346967f, 0, kGroundNormal)};
  const HitAgreement a = compare_hits({&kNearGround, 1}, device, reference, kOneTriangle, 1e-4, "ground");
  EXPECT_EQ(a.disagreements, 0u) << a.first_disagreement;
  EXPECT_GT(a.max_relative_error, 1e-4);  // beyond the tolerance alone
}

TEST(Verify, WrongHitStillDisagrees) {
  // The same ray, Embree's hit 1 % further: far beyond any rounding.
  const std::vector<gpu::Hit> device{{0.0040424997f, 0}};
  const std::vector<RTCRayHit> reference{embree_hit(0.0040424997f * 1.01f, 0, kGroundNormal)};
  const HitAgreement a = compare_hits({&kNearGround, 1}, device, reference, kOneTriangle, 1e-4, "ground");
  EXPECT_EQ(a.disagreements, 1u);
}

TEST(Verify, GrazingRaysAllowMoreRounding) {
  // t = 100 along a ray whose direction meets the normal at cos = 1e-3: the
  // plane distance is ill-conditioned, 2e-4 relative is rounding; head-on it is not.
  const std::vector<gpu::Ray> rays(1, gpu::Ray{0, 0, 0, 0, 0, 0, -1, 1e30f});
  const std::vector<gpu::Hit> device{{100.0f, 0}};
  const std::vector<RTCRayHit> grazing_hit{embree_hit(100.02f, 0, {1, 0, 1e-3f})}, head_on_hit{embree_hit(100.02f, 0)};
  const HitAgreement grazing = compare_hits(rays, device, grazing_hit, kOneTriangle, 1e-4, "grazing");
  EXPECT_EQ(grazing.disagreements, 0u) << grazing.first_disagreement;
  const HitAgreement head_on = compare_hits(rays, device, head_on_hit, kOneTriangle, 1e-4, "head-on");
  EXPECT_EQ(head_on.disagreements, 1u);
}

}  // namespace
}  // namespace wbvh
