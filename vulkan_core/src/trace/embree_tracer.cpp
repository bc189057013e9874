#include "trace/embree_tracer.h"

#include "params/build_config.h"

#include <cmath>
#include <limits>

#include "trace/camera.h"

namespace wbvh {
namespace {

// --- Mirrors of shaders/trace/path.glsl, formula for formula. ---------------
struct Vec3 {
  float x, y, z;
};
Vec3 operator+(Vec3 a, Vec3 b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
Vec3 operator-(Vec3 a, Vec3 b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
Vec3 operator*(Vec3 a, float s) { return {a.x * s, a.y * s, a.z * s}; }
Vec3 operator*(float s, Vec3 a) { return a * s; }
float dot(Vec3 a, Vec3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
Vec3 cross(Vec3 a, Vec3 b) { return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x}; }
Vec3 normalize(Vec3 v) { return v * (1.0f / std::sqrt(dot(v, v))); }
Vec3 vec(const std::array<float, 3>& a) { return {a[0], a[1], a[2]}; }

std::uint32_t pcg_hash(std::uint32_t v) {
  const std::uint32_t state = v * 747796405u + 2891336453u;
  const std::uint32_t word = ((state >> ((state >> 28u) + 4u)) ^ state) * 277803737u;
  return (word >> 22u) ^ word;
}

float random_unit(std::uint32_t pixel, std::uint32_t sample, std::uint32_t bounce, std::uint32_t dimension) {
  const std::uint32_t h = pcg_hash(pixel ^ pcg_hash(sample ^ pcg_hash(bounce * 4u + dimension)));
  return static_cast<float>(h >> 8u) * (1.0f / 16777216.0f);
}

Vec3 sky(Vec3 d) {
  const float t = 0.5f * (d.y + 1.0f);
  return {1.0f + (0.5f - 1.0f) * t, 1.0f + (0.7f - 1.0f) * t, 1.0f + (1.0f - 1.0f) * t};
}

Vec3 cosine_direction(Vec3 n, float u1, float u2) {
  const float s = n.z >= 0.0f ? 1.0f : -1.0f;
  const float a = -1.0f / (s + n.z);
  const float b = n.x * n.y * a;
  const Vec3 t1{1.0f + s * n.x * n.x * a, s * b, -s * n.x};
  const Vec3 t2{b, s + n.y * n.y * a, -n.y};
  const float phi = 6.28318530717958647692f * u1;
  const float r = std::sqrt(u2);
  return normalize(t1 * (r * std::cos(phi)) + t2 * (r * std::sin(phi)) + n * std::sqrt(std::max(0.0f, 1.0f - u2)));
}

struct Path {
  std::uint32_t pixel;
  Vec3 throughput;
};

void set_ray(RTCRayHit& e, Vec3 origin, Vec3 dir) {
  e = {};
  e.ray.org_x = origin.x, e.ray.org_y = origin.y, e.ray.org_z = origin.z, e.ray.tnear = 0.0f;
  e.ray.dir_x = dir.x, e.ray.dir_y = dir.y, e.ray.dir_z = dir.z;
  e.ray.tfar = std::numeric_limits<float>::infinity();
  e.ray.mask = 0xFFFFFFFFu;
  e.hit.geomID = RTC_INVALID_GEOMETRY_ID;
  e.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
}

}  // namespace

EmbreeTracer::EmbreeTracer(const EmbreeScene& scene, std::span<const gpu::Triangle> triangles, float ray_offset,
                           const TraceConfig& config)
    : scene_(scene), triangles_(triangles), ray_offset_(ray_offset), config_(config) {
  validate(config_, BuildConfig{}.arity, "embree");  // Embree builds its own BVH
}

RenderResult EmbreeTracer::render(const View& view, std::uint32_t samples) const {
  if (samples == 0) samples = config_.spp;
  const CameraFrame frame = camera_frame(view, config_.resolution);
  const std::uint32_t width = config_.resolution.x, pixels = config_.pixels();
  RenderResult result;
  result.image.assign(3ull * pixels, 0.0f);
  result.launches.resize(samples * (config_.bounces + 1));
  std::vector<RTCRayHit> rays(pixels), next_rays;
  std::vector<Path> paths(pixels), next_paths;
  for (std::uint32_t s = 0; s < samples; ++s) {
    rays.resize(pixels);
    paths.resize(pixels);
    for (std::uint32_t pixel = 0; pixel < pixels; ++pixel) {
      const float x = static_cast<float>(pixel % width) + random_unit(pixel, s, 0, 0);
      const float y = static_cast<float>(pixel / width) + random_unit(pixel, s, 0, 1);
      const Vec3 d = normalize(vec(frame.corner) + x * vec(frame.right) + y * vec(frame.down));
      set_ray(rays[pixel], vec(frame.origin), d);
      paths[pixel] = {pixel, {1.0f, 1.0f, 1.0f}};
    }
    for (std::uint32_t bounce = 0; bounce <= config_.bounces; ++bounce) {
      LaunchResult& launch = result.launches[s * (config_.bounces + 1) + bounce];
      launch.rays = launch.finished = static_cast<std::uint32_t>(rays.size());
      launch.ms = scene_.intersect(rays, bounce == 0);
      next_rays.clear();
      next_paths.clear();
      for (std::size_t i = 0; i < rays.size(); ++i) {
        const RTCRayHit& e = rays[i];
        const Path& path = paths[i];
        const Vec3 d{e.ray.dir_x, e.ray.dir_y, e.ray.dir_z};
        if (e.hit.geomID == RTC_INVALID_GEOMETRY_ID) {
          const Vec3 light = sky(d);
          result.image[3 * path.pixel + 0] += path.throughput.x * light.x;
          result.image[3 * path.pixel + 1] += path.throughput.y * light.y;
          result.image[3 * path.pixel + 2] += path.throughput.z * light.z;
        } else if (bounce < config_.bounces) {
          const gpu::Triangle& tri = triangles_[e.hit.primID];
          const Vec3 v0{tri.v0x, tri.v0y, tri.v0z};
          Vec3 n = cross(Vec3{tri.v1x, tri.v1y, tri.v1z} - v0, Vec3{tri.v2x, tri.v2y, tri.v2z} - v0);
          const float len = std::sqrt(dot(n, n));
          n = len > 0.0f ? n * (1.0f / len) : d * -1.0f;
          if (dot(n, d) > 0.0f) n = n * -1.0f;
          const Vec3 p = Vec3{e.ray.org_x, e.ray.org_y, e.ray.org_z} + e.ray.tfar * d + n * ray_offset_;
          const Vec3 dir = cosine_direction(n, random_unit(path.pixel, s, bounce + 1, 0),
                                            random_unit(path.pixel, s, bounce + 1, 1));
          next_rays.emplace_back();
          set_ray(next_rays.back(), p, dir);
          next_paths.push_back({path.pixel, path.throughput * kAlbedo});
        }
      }
      std::swap(rays, next_rays);
      std::swap(paths, next_paths);
      result.total_ms += launch.ms;
    }
  }
  for (float& v : result.image) v /= static_cast<float>(samples);
  return result;
}

}  // namespace wbvh
