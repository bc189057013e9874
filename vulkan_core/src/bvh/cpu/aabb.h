#pragma once
#include <algorithm>
#include <limits>

#include "common/layout.h"

namespace wbvh::cpu {

// Box arithmetic exactly as bvh/README.md writes it (single precision, in
// that order), shared by every stage, the checker and the statistics.

inline constexpr gpu::Aabb kEmptyAabb{
    std::numeric_limits<float>::infinity(),  std::numeric_limits<float>::infinity(),
    std::numeric_limits<float>::infinity(),  -std::numeric_limits<float>::infinity(),
    -std::numeric_limits<float>::infinity(), -std::numeric_limits<float>::infinity()};

inline gpu::Aabb box_union(const gpu::Aabb& a, const gpu::Aabb& b) {
  return {std::min(a.min_x, b.min_x), std::min(a.min_y, b.min_y), std::min(a.min_z, b.min_z),
          std::max(a.max_x, b.max_x), std::max(a.max_y, b.max_y), std::max(a.max_z, b.max_z)};
}

// Half the surface area: dx*dy + dy*dz + dz*dx.
inline float area(const gpu::Aabb& b) {
  const float dx = b.max_x - b.min_x;
  const float dy = b.max_y - b.min_y;
  const float dz = b.max_z - b.min_z;
  return dx * dy + dy * dz + dz * dx;
}

// The same formula in double, for statistics.
inline double area_double(const gpu::Aabb& b) {
  const double dx = double(b.max_x) - double(b.min_x);
  const double dy = double(b.max_y) - double(b.min_y);
  const double dz = double(b.max_z) - double(b.min_z);
  return dx * dy + dy * dz + dz * dx;
}

inline gpu::Aabb triangle_box(const gpu::Triangle& t) {
  return {std::min({t.v0x, t.v1x, t.v2x}), std::min({t.v0y, t.v1y, t.v2y}),
          std::min({t.v0z, t.v1z, t.v2z}), std::max({t.v0x, t.v1x, t.v2x}),
          std::max({t.v0y, t.v1y, t.v2y}), std::max({t.v0z, t.v1z, t.v2z})};
}

inline gpu::Aabb node_box(const gpu::BinaryNode& n) {
  return {n.min_x, n.min_y, n.min_z, n.max_x, n.max_y, n.max_z};
}

inline gpu::BinaryNode make_node(const gpu::Aabb& b, gpu::uint left, gpu::uint right) {
  return {b.min_x, b.min_y, b.min_z, left, b.max_x, b.max_y, b.max_z, right};
}

// False for NaN coordinates, so a corrupted box never passes a check.
inline bool contains(const gpu::Aabb& outer, const gpu::Aabb& inner) {
  return outer.min_x <= inner.min_x && outer.min_y <= inner.min_y && outer.min_z <= inner.min_z &&
         outer.max_x >= inner.max_x && outer.max_y >= inner.max_y && outer.max_z >= inner.max_z;
}

}  // namespace wbvh::cpu
