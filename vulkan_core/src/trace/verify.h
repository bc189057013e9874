#pragma once
#include <embree3/rtcore.h>

#include <cstdint>
#include <span>
#include <string>

#include "common/layout.h"

namespace wbvh {

// How the device's closest hits compare with Embree's on the same rays.
struct HitAgreement {
  std::uint64_t rays = 0;
  std::uint64_t disagreements = 0;  // hit vs miss, or distances further apart than tolerance + float error
  std::uint64_t id_ties = 0;        // same distance within tolerance, different triangles
  double max_relative_error = 0;    // of the distance, over rays both hit and agree on
  std::string first_disagreement;   // a readable example, empty when none

  void add(const HitAgreement& other);
  double disagreement_fraction() const { return rays ? double(disagreements) / double(rays) : 0.0; }
};

// `device` holds reordered triangle indices, mapped through `triangle_ids`
// to the original ones Embree reports. Two hits agree when their distances
// differ by at most `tolerance` relative plus the float error both tracers'
// arithmetic may make at the hit's scale (verify.cpp). `what` labels the example.
HitAgreement compare_hits(std::span<const gpu::Ray> rays, std::span<const gpu::Hit> device,
                          std::span<const RTCRayHit> embree, std::span<const std::uint32_t> triangle_ids,
                          double tolerance, const std::string& what);

}  // namespace wbvh
