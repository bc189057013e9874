// Camera rays and diffuse shading of the wavefront path tracer. Mirrored
// exactly (same formulas, same order) by the Embree backend in
// src/trace/embree_tracer.cpp.
#ifndef WBVH_TRACE_PATH_GLSL
#define WBVH_TRACE_PATH_GLSL

#include "trace/resources.glsl"

// PCG hash (Jarzynski & Olano 2020): stateless, so every pixel, sample and
// bounce gets the same random numbers in every run and on every backend.
uint pcg_hash(uint v) {
  const uint state = v * 747796405u + 2891336453u;
  const uint word = ((state >> ((state >> 28u) + 4u)) ^ state) * 277803737u;
  return (word >> 22u) ^ word;
}

// Uniform in [0, 1): 24 random bits. `dimension` 0/1 per use.
float random_unit(uint pixel, uint sample_index, uint bounce, uint dimension) {
  const uint h = pcg_hash(pixel ^ pcg_hash(sample_index ^ pcg_hash(bounce * 4u + dimension)));
  return float(h >> 8u) * (1.0 / 16777216.0);
}

// Pinhole camera, jittered within the pixel (bounce index 0 of the RNG).
Ray primary_ray(uint pixel, uint sample_index) {
  const float x = float(pixel % pc.width) + random_unit(pixel, sample_index, 0u, 0u);
  const float y = float(pixel / pc.width) + random_unit(pixel, sample_index, 0u, 1u);
  const vec3 d = normalize(vec3(pc.corner_x, pc.corner_y, pc.corner_z) + x * vec3(pc.right_x, pc.right_y, pc.right_z) +
                           y * vec3(pc.down_x, pc.down_y, pc.down_z));
  return Ray(pc.origin_x, pc.origin_y, pc.origin_z, 0.0, d.x, d.y, d.z, kInfinity);
}

// Environment light: white at the horizon, blue towards +y.
vec3 sky(vec3 d) { return mix(vec3(1.0), vec3(0.5, 0.7, 1.0), 0.5 * (d.y + 1.0)); }

// Cosine-weighted direction about the unit normal n (orthonormal basis of
// Duff et al. 2017); with it the Lambertian throughput is just the albedo.
vec3 cosine_direction(vec3 n, float u1, float u2) {
  const float s = n.z >= 0.0 ? 1.0 : -1.0;
  const float a = -1.0 / (s + n.z);
  const float b = n.x * n.y * a;
  const vec3 t1 = vec3(1.0 + s * n.x * n.x * a, s * b, -s * n.x);
  const vec3 t2 = vec3(b, s + n.y * n.y * a, -n.y);
  const float phi = 6.28318530717958647692 * u1;
  const float r = sqrt(u2);
  return normalize(t1 * (r * cos(phi)) + t2 * (r * sin(phi)) + n * sqrt(max(0.0, 1.0 - u2)));
}

// Shades ray i of launch `slot` (bounce `bounce`): a miss adds the sky to its
// pixel; a hit below the bounce limit casts the next diffuse ray, compacted
// into launch slot + 1 with one atomic per subgroup. Called by every lane in
// subgroup-uniform control flow; `valid` is false for lanes without a ray.
void shade_ray(uint slot, uint bounce, uint sample_index, uint i, bool valid) {
  bool continues = false;
  Ray next;
  PathState path;
  if (valid) {
    const Ray ray = rays[ray_base(slot) + i];
    const Hit hit = hits[hit_base(slot) + i];
    path = paths[ray_base(slot) + i];
    const vec3 d = vec3(ray.dx, ray.dy, ray.dz);
    const vec3 throughput = vec3(path.throughput_r, path.throughput_g, path.throughput_b);
    if (hit.triangle == kInvalidIndex) {
      const vec3 light = throughput * sky(d);
      image[3u * path.pixel + 0u] += light.r;
      image[3u * path.pixel + 1u] += light.g;
      image[3u * path.pixel + 2u] += light.b;
    } else if (bounce < pc.bounces) {
      const Triangle tri = triangle_at(hit.triangle);
      const vec3 v0 = vec3(tri.v0x, tri.v0y, tri.v0z);
      vec3 n = cross(vec3(tri.v1x, tri.v1y, tri.v1z) - v0, vec3(tri.v2x, tri.v2y, tri.v2z) - v0);
      const float len = length(n);
      n = len > 0.0 ? n / len : -d;
      if (dot(n, d) > 0.0) n = -n;
      const vec3 p = vec3(ray.ox, ray.oy, ray.oz) + hit.t * d + n * pc.ray_offset;
      const vec3 dir = cosine_direction(n, random_unit(path.pixel, sample_index, bounce + 1u, 0u),
                                        random_unit(path.pixel, sample_index, bounce + 1u, 1u));
      next = Ray(p.x, p.y, p.z, 0.0, dir.x, dir.y, dir.z, kInfinity);
      path.throughput_r *= pc.albedo;
      path.throughput_g *= pc.albedo;
      path.throughput_b *= pc.albedo;
      continues = true;
    }
  }
  const uvec4 continuing = subgroupBallot(continues);
  const uint continue_count = subgroupBallotBitCount(continuing);
  if (continue_count == 0u) return;
  uint first = 0u;
  if (subgroupElect()) first = atomicAdd(slots[slot + 1u].ray_count, continue_count);
  first = subgroupBroadcastFirst(first);
  if (continues) {
    const uint j = ray_base(slot + 1u) + first + subgroupBallotExclusiveBitCount(continuing);
    rays[j] = next;
    paths[j] = path;
  }
}

// Writes primary ray `pixel` of a sample into launch `slot`.
void generate_ray(uint slot, uint sample_index, uint pixel) {
  rays[ray_base(slot) + pixel] = primary_ray(pixel, sample_index);
  paths[ray_base(slot) + pixel] = PathState(pixel, 1.0, 1.0, 1.0);
}

#endif
