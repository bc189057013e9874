#pragma once
// Small procedural meshes for the build tests (CPU reference and device).
// Header-only because the test target compiles only *_test.cpp files; include
// it by its path relative to the including test file.
// Every value comes from splitmix64 and plain float arithmetic, so a seed gives
// the same triangles on every platform (no std:: distributions).
#include <cstdint>
#include <vector>

#include "common/layout.h"

namespace wbvh::test {

class SplitMix64 {
 public:
  explicit SplitMix64(std::uint64_t seed) : state_(seed) {}
  std::uint64_t next() {
    std::uint64_t z = (state_ += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  // Uniform in [0, 1): the top 24 bits, exactly representable.
  float unit() { return static_cast<float>(next() >> 40) * (1.0f / 16777216.0f); }
  // Uniform in [-1, 1).
  float signed_unit() { return unit() * 2.0f - 1.0f; }

 private:
  std::uint64_t state_;
};

inline gpu::Triangle make_triangle(float ax, float ay, float az, float bx, float by, float bz,
                                   float cx, float cy, float cz) {
  return {ax, ay, az, bx, by, bz, cx, cy, cz};
}

// A triangle whose box is exactly [x0, x1] x [0, 1] x [0, 1], for trees whose
// areas are computed by hand: area = 2 * (x1 - x0) + 1.
inline gpu::Triangle box_triangle(float x0, float x1) {
  return make_triangle(x0, 0.0f, 0.0f, x1, 1.0f, 0.0f, x0, 0.0f, 1.0f);
}

// Triangles with centres uniform in the unit cube and vertices within `size`
// of their centre on each axis.
inline std::vector<gpu::Triangle> random_triangles(std::size_t count, std::uint64_t seed,
                                                   float size = 0.02f) {
  SplitMix64 rng(seed);
  std::vector<gpu::Triangle> out(count);
  for (gpu::Triangle& t : out) {
    const float x = rng.unit(), y = rng.unit(), z = rng.unit();
    float* v = &t.v0x;
    for (int k = 0; k < 9; k += 3) {
      v[k] = x + size * rng.signed_unit();
      v[k + 1] = y + size * rng.signed_unit();
      v[k + 2] = z + size * rng.signed_unit();
    }
  }
  return out;
}

// `count` copies of one triangle: every box, centroid and Morton code ties.
inline std::vector<gpu::Triangle> coincident_triangles(std::size_t count) {
  const gpu::Triangle t = make_triangle(0.25f, 0.5f, 0.75f, 1.0f, 0.5f, 0.5f, 0.5f, 1.0f, 0.0f);
  return std::vector<gpu::Triangle>(count, t);
}

// Zero-area triangles, cycling through: all three vertices equal (a point),
// two vertices equal (a segment), three distinct collinear vertices.
inline std::vector<gpu::Triangle> degenerate_triangles(std::size_t count, std::uint64_t seed) {
  SplitMix64 rng(seed);
  std::vector<gpu::Triangle> out(count);
  for (std::size_t i = 0; i < count; ++i) {
    const float x = rng.unit(), y = rng.unit(), z = rng.unit();
    const float dx = 0.05f * rng.signed_unit(), dy = 0.05f * rng.signed_unit(),
                dz = 0.05f * rng.signed_unit();
    switch (i % 3) {
      case 0:
        out[i] = make_triangle(x, y, z, x, y, z, x, y, z);
        break;
      case 1:
        out[i] = make_triangle(x, y, z, x, y, z, x + dx, y + dy, z + dz);
        break;
      default:
        out[i] = make_triangle(x, y, z, x + dx, y + dy, z + dz, x + 2 * dx, y + 2 * dy,
                               z + 2 * dz);
    }
  }
  return out;
}

// Random triangles lying in the plane z = 0.5: every box is flat.
inline std::vector<gpu::Triangle> flat_triangles(std::size_t count, std::uint64_t seed) {
  std::vector<gpu::Triangle> out = random_triangles(count, seed);
  for (gpu::Triangle& t : out) t.v0z = t.v1z = t.v2z = 0.5f;
  return out;
}

// Long thin slivers (length 0.5 along a random axis, width 1e-3): boxes that
// overlap a lot, the hard case for SAH.
inline std::vector<gpu::Triangle> sliver_triangles(std::size_t count, std::uint64_t seed) {
  SplitMix64 rng(seed);
  std::vector<gpu::Triangle> out(count);
  for (gpu::Triangle& t : out) {
    const float p[3] = {rng.unit(), rng.unit(), rng.unit()};
    const std::uint64_t axis = rng.next() % 3;
    float* v = &t.v0x;
    for (int k = 0; k < 3; ++k) {
      v[k] = p[k];
      v[3 + k] = p[k] + (k == int(axis) ? 0.5f : 0.0f);
      v[6 + k] = p[k] + (k == int((axis + 1) % 3) ? 1e-3f : 0.0f);
    }
  }
  return out;
}

}  // namespace wbvh::test
