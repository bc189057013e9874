#include "bvh/embree_build.h"

#include <embree3/rtcore.h>

#include <chrono>
#include <string>

#include "common/error.h"

namespace wbvh {

std::vector<double> time_embree_build(std::span<const gpu::Triangle> triangles, std::uint32_t threads,
                                      std::uint32_t repetitions) {
  const std::string config = "threads=" + std::to_string(threads);
  RTCDevice device = rtcNewDevice(config.c_str());
  if (!device) throw Error("Embree: rtcNewDevice failed (" + std::to_string(rtcGetDeviceError(nullptr)) + ")");
  std::vector<double> samples;
  for (std::uint32_t r = 0; r < repetitions; ++r) {
    RTCScene scene = rtcNewScene(device);
    RTCGeometry geometry = rtcNewGeometry(device, RTC_GEOMETRY_TYPE_TRIANGLE);
    auto* vertices = static_cast<float*>(rtcSetNewGeometryBuffer(geometry, RTC_BUFFER_TYPE_VERTEX, 0,
                                                                 RTC_FORMAT_FLOAT3, 3 * sizeof(float),
                                                                 triangles.size() * 3));
    auto* indices = static_cast<std::uint32_t*>(rtcSetNewGeometryBuffer(
        geometry, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 3 * sizeof(std::uint32_t), triangles.size()));
    if (!vertices || !indices) throw Error("Embree: out of memory for " + std::to_string(triangles.size()) + " triangles",
                                           ExitCode::kOutOfMemory);
    for (std::size_t i = 0; i < triangles.size(); ++i) {
      const float* v = &triangles[i].v0x;
      for (int k = 0; k < 9; ++k) vertices[9 * i + k] = v[k];
      for (int k = 0; k < 3; ++k) indices[3 * i + k] = static_cast<std::uint32_t>(3 * i + k);
    }
    rtcCommitGeometry(geometry);
    rtcAttachGeometry(scene, geometry);
    rtcReleaseGeometry(geometry);
    const auto start = std::chrono::steady_clock::now();
    rtcCommitScene(scene);
    samples.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count());
    if (rtcGetDeviceError(device) != RTC_ERROR_NONE) throw Error("Embree: rtcCommitScene failed");
    rtcReleaseScene(scene);
  }
  rtcReleaseDevice(device);
  return samples;
}

}  // namespace wbvh
