// Camera rays and diffuse shading of the wavefront path tracer in Slang: the
// twin of trace/path.glsl (same formulas in the same order), used by the
// Slang single kernel (single_kernel.slang).
__exported import resources;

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
  return float(h >> 8u) * (1.0f / 16777216.0f);
}

// Pinhole camera, jittered within the pixel (bounce index 0 of the RNG).
Ray primary_ray(uint pixel, uint sample_index) {
  const float x = float(pixel % pc.width) + random_unit(pixel, sample_index, 0u, 0u);
  const float y = float(pixel / pc.width) + random_unit(pixel, sample_index, 0u, 1u);
  const float3 d = normalize(float3(pc.corner_x, pc.corner_y, pc.corner_z) + x * float3(pc.right_x, pc.right_y, pc.right_z) +
                             y * float3(pc.down_x, pc.down_y, pc.down_z));
  return { pc.origin_x, pc.origin_y, pc.origin_z, 0.0f, d.x, d.y, d.z, kInfinity };
}

// Environment light: white at the horizon, blue towards +y.
float3 sky(float3 d) { return lerp(float3(1.0f), float3(0.5f, 0.7f, 1.0f), 0.5f * (d.y + 1.0f)); }

// Cosine-weighted direction about the unit normal n (orthonormal basis of
// Duff et al. 2017); with it the Lambertian throughput is just the albedo.
float3 cosine_direction(float3 n, float u1, float u2) {
  const float s = n.z >= 0.0f ? 1.0f : -1.0f;
  const float a = -1.0f / (s + n.z);
  const float b = n.x * n.y * a;
  const float3 t1 = float3(1.0f + s * n.x * n.x * a, s * b, -s * n.x);
  const float3 t2 = float3(b, s + n.y * n.y * a, -n.y);
  const float phi = 6.28318530717958647692f * u1;
  const float r = sqrt(u2);
  return normalize(t1 * (r * cos(phi)) + t2 * (r * sin(phi)) + n * sqrt(max(0.0f, 1.0f - u2)));
}

// Shades ray i of launch `slot` (bounce `bounce`): a miss adds the sky to its
// pixel; a hit below the bounce limit casts the next diffuse ray, compacted
// into launch slot + 1 with one atomic per subgroup. Called by every lane in
// subgroup-uniform control flow; `valid` is false for lanes without a ray.
void shade_ray(uint slot, uint bounce, uint sample_index, uint i, bool valid) {
  bool continues = false;
  Ray next = {};
  PathState path = {};
  if (valid) {
    const Ray ray = rays[ray_base(slot) + i];
    const Hit hit = hits[hit_base(slot) + i];
    path = paths[ray_base(slot) + i];
    const float3 d = float3(ray.dx, ray.dy, ray.dz);
    const float3 throughput = float3(path.throughput_r, path.throughput_g, path.throughput_b);
    if (hit.triangle == kInvalidIndex) {
      const float3 light = throughput * sky(d);
      image[3u * path.pixel + 0u] += light.r;
      image[3u * path.pixel + 1u] += light.g;
      image[3u * path.pixel + 2u] += light.b;
    } else if (bounce < pc.bounces) {
      const Triangle tri = WideBvh.triangle(hit.triangle);
      const float3 v0 = float3(tri.v0x, tri.v0y, tri.v0z);
      float3 n = cross(float3(tri.v1x, tri.v1y, tri.v1z) - v0, float3(tri.v2x, tri.v2y, tri.v2z) - v0);
      const float len = length(n);
      n = len > 0.0f ? n / len : -d;
      if (dot(n, d) > 0.0f) n = -n;
      const float3 p = float3(ray.ox, ray.oy, ray.oz) + hit.t * d + n * pc.ray_offset;
      const float3 dir = cosine_direction(n, random_unit(path.pixel, sample_index, bounce + 1u, 0u),
                                          random_unit(path.pixel, sample_index, bounce + 1u, 1u));
      next = { p.x, p.y, p.z, 0.0f, dir.x, dir.y, dir.z, kInfinity };
      path.throughput_r *= pc.albedo;
      path.throughput_g *= pc.albedo;
      path.throughput_b *= pc.albedo;
      continues = true;
    }
  }
  const uint continue_count = WaveActiveCountBits(continues);
  if (continue_count == 0u) return;
  uint first = 0u;
  if (WaveIsFirstLane())
    first = TraceState.atomic_add(TraceState.slot_word(slot + 1u, kSlotRayCountWord), continue_count);
  first = WaveReadLaneFirst(first);
  if (continues) {
    const uint j = ray_base(slot + 1u) + first + WavePrefixCountBits(continues);
    rays[j] = next;
    paths[j] = path;
  }
}

// Writes primary ray `pixel` of a sample into launch `slot`.
void generate_ray(uint slot, uint sample_index, uint pixel) {
  rays[ray_base(slot) + pixel] = primary_ray(pixel, sample_index);
  paths[ray_base(slot) + pixel] = { pixel, 1.0f, 1.0f, 1.0f };
}
