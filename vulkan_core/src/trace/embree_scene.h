#pragma once
#include <embree3/rtcore.h>

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "common/layout.h"

namespace wbvh {

// Embree 3 over a triangle soup (primitive id = index in the span), robust
// mode, default build quality; closest hits traced in streams
// (rtcIntersect1M) by `threads` host threads.
class EmbreeScene {
 public:
  // The largest ray origin or direction component Embree traces: its ray
  // validity test (RayK::valid, FLT_LARGE) fails beyond it, and the assertion
  // (kept in Debian's build) aborts the process. By experiment: an origin at
  // 1.844e18 traces, at 1.8441e18 aborts; the BVH build takes any float. Hit
  // points start the next bounce's rays, so a scene with a coordinate beyond
  // it cannot be path traced (ExitCode::kUnsupported, from the constructor).
  static constexpr float kMaxCoordinate = 1.844e18f;

  EmbreeScene(std::span<const gpu::Triangle> triangles, std::uint32_t threads);
  ~EmbreeScene();
  EmbreeScene(const EmbreeScene&) = delete;
  EmbreeScene& operator=(const EmbreeScene&) = delete;

  double build_ms() const { return build_ms_; }
  std::uint32_t threads() const { return threads_; }
  static const char* api() { return "rtcIntersect1M"; }
  static std::string version() { return RTC_VERSION_STRING; }

  // Closest hits of `rays`, in place; returns the wall time of the tracing
  // alone in milliseconds. Coherent rays (primary) are traced as such. A ray
  // beyond kMaxCoordinate (a camera that far out) is ExitCode::kUnsupported.
  double intersect(std::vector<RTCRayHit>& rays, bool coherent) const;

  static std::vector<RTCRayHit> to_embree(std::span<const gpu::Ray> rays);
  static gpu::Hit hit_of(const RTCRayHit& ray);

 private:
  RTCDevice device_ = nullptr;
  RTCScene scene_ = nullptr;
  std::uint32_t threads_;
  double build_ms_ = 0;
};

}  // namespace wbvh
