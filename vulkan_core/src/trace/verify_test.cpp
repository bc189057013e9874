#include "trace/verify.h"

#include <gtest/gtest.h>

namespace wbvh {
namespace {

RTCRayHit embree_hit(float t, unsigned prim) {
  RTCRayHit h{};
  h.ray.tfar = t;
  h.hit.geomID = prim == RTC_INVALID_GEOMETRY_ID ? RTC_INVALID_GEOMETRY_ID : 0;
  h.hit.primID = prim;
  return h;
}

TEST(Verify, CountsDisagreementsAndTies) {
  // Device triangle ids are reordered: device 0 is original 2, 1 is 0, 2 is 1.
  const std::vector<std::uint32_t> ids{2, 0, 1};
  const std::vector<gpu::Ray> rays(6);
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

}  // namespace
}  // namespace wbvh
