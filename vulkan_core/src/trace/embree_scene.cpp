#include "trace/embree_scene.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <sstream>
#include <thread>

#include "common/error.h"

namespace wbvh {
namespace {

// Rays per stream call: large enough for Embree's stream tracer to form
// packets, small enough to balance the threads.
constexpr std::size_t kStreamRays = 256;

[[noreturn]] void fail(RTCDevice device, const std::string& what) {
  throw Error("Embree: " + what + " failed (error " + std::to_string(rtcGetDeviceError(device)) + ")");
}

std::string text(double value, int digits = 9) {
  std::ostringstream s;
  s.precision(digits);
  s << value;
  return s.str();
}

bool within_limit(float value) { return std::abs(value) <= EmbreeScene::kMaxCoordinate; }  // false for NaN

}  // namespace

EmbreeScene::EmbreeScene(std::span<const gpu::Triangle> triangles, std::uint32_t threads) : threads_(threads) {
  const float* coordinates = triangles.empty() ? nullptr : &triangles.front().v0x;
  const float* largest = std::max_element(coordinates, coordinates + 9 * triangles.size(),
                                          [](float a, float b) { return std::abs(a) < std::abs(b); });
  if (largest != coordinates + 9 * triangles.size() && !within_limit(*largest))
    throw Error("Embree cannot trace this scene: triangle " + std::to_string((largest - coordinates) / 9) +
                    " has coordinate " + text(*largest) + ", beyond the +-" + text(kMaxCoordinate, 4) +
                    " Embree accepts for ray origins (hit points start the next rays)",
                ExitCode::kUnsupported);
  const std::string config = "threads=" + std::to_string(threads);
  device_ = rtcNewDevice(config.c_str());
  if (!device_) fail(nullptr, "rtcNewDevice");
  scene_ = rtcNewScene(device_);
  rtcSetSceneFlags(scene_, RTC_SCENE_FLAG_ROBUST);
  RTCGeometry geometry = rtcNewGeometry(device_, RTC_GEOMETRY_TYPE_TRIANGLE);
  auto* vertices = static_cast<float*>(rtcSetNewGeometryBuffer(geometry, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3,
                                                               3 * sizeof(float), triangles.size() * 3));
  auto* indices = static_cast<std::uint32_t*>(rtcSetNewGeometryBuffer(
      geometry, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 3 * sizeof(std::uint32_t), triangles.size()));
  if (!vertices || !indices)
    throw Error("Embree: out of memory for " + std::to_string(triangles.size()) + " triangles", ExitCode::kOutOfMemory);
  for (std::size_t i = 0; i < triangles.size(); ++i) {
    const float* v = &triangles[i].v0x;
    std::copy(v, v + 9, vertices + 9 * i);
    for (std::uint32_t k = 0; k < 3; ++k) indices[3 * i + k] = static_cast<std::uint32_t>(3 * i + k);
  }
  rtcCommitGeometry(geometry);
  rtcAttachGeometry(scene_, geometry);
  rtcReleaseGeometry(geometry);
  const auto start = std::chrono::steady_clock::now();
  rtcCommitScene(scene_);
  build_ms_ = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  if (rtcGetDeviceError(device_) != RTC_ERROR_NONE) fail(device_, "rtcCommitScene");
}

EmbreeScene::~EmbreeScene() {
  rtcReleaseScene(scene_);
  rtcReleaseDevice(device_);
}

double EmbreeScene::intersect(std::vector<RTCRayHit>& rays, bool coherent) const {
  for (std::size_t i = 0; i < rays.size(); ++i) {
    const RTCRay& r = rays[i].ray;
    if (!(within_limit(r.org_x) && within_limit(r.org_y) && within_limit(r.org_z) && within_limit(r.dir_x) &&
          within_limit(r.dir_y) && within_limit(r.dir_z)))
      throw Error("Embree cannot trace ray " + std::to_string(i) + " (origin " + text(r.org_x) + " " + text(r.org_y) +
                      " " + text(r.org_z) + ", direction " + text(r.dir_x) + " " + text(r.dir_y) + " " +
                      text(r.dir_z) + "): a component is beyond the +-" + text(kMaxCoordinate, 4) + " Embree accepts",
                  ExitCode::kUnsupported);
  }
  std::atomic<std::size_t> next{0};
  auto work = [&] {
    RTCIntersectContext context;
    rtcInitIntersectContext(&context);
    context.flags = coherent ? RTC_INTERSECT_CONTEXT_FLAG_COHERENT : RTC_INTERSECT_CONTEXT_FLAG_INCOHERENT;
    for (std::size_t first; (first = next.fetch_add(kStreamRays)) < rays.size();)
      rtcIntersect1M(scene_, &context, rays.data() + first,
                     static_cast<unsigned>(std::min(kStreamRays, rays.size() - first)), sizeof(RTCRayHit));
  };
  const auto start = std::chrono::steady_clock::now();
  std::vector<std::jthread> helpers;
  for (std::uint32_t t = 1; t < threads_; ++t) helpers.emplace_back(work);
  work();
  helpers.clear();  // joins
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
}

std::vector<RTCRayHit> EmbreeScene::to_embree(std::span<const gpu::Ray> rays) {
  std::vector<RTCRayHit> out(rays.size());
  for (std::size_t i = 0; i < rays.size(); ++i) {
    const gpu::Ray& r = rays[i];
    RTCRayHit& e = out[i];
    e.ray.org_x = r.ox, e.ray.org_y = r.oy, e.ray.org_z = r.oz, e.ray.tnear = r.tmin;
    e.ray.dir_x = r.dx, e.ray.dir_y = r.dy, e.ray.dir_z = r.dz, e.ray.tfar = r.tmax;
    e.ray.time = 0.0f;
    e.ray.mask = 0xFFFFFFFFu;
    e.ray.id = 0;
    e.ray.flags = 0;
    e.hit.geomID = RTC_INVALID_GEOMETRY_ID;
    e.hit.primID = RTC_INVALID_GEOMETRY_ID;
    e.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
  }
  return out;
}

gpu::Hit EmbreeScene::hit_of(const RTCRayHit& ray) {
  if (ray.hit.geomID == RTC_INVALID_GEOMETRY_ID) return {ray.ray.tfar, gpu::kInvalidIndex};
  return {ray.ray.tfar, ray.hit.primID};
}

}  // namespace wbvh
