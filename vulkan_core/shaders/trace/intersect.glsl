// Intersection tests: the lane's ray, the watertight ray-triangle test and
// the ray-box slab test. Used by every node layout (nodes_*.glsl) and by the
// traversal loop (traversal.glsl).
#ifndef WBVH_TRACE_INTERSECT_GLSL
#define WBVH_TRACE_INTERSECT_GLSL

#include "trace/resources.glsl"

// Ize 2013, "Robust BVH Ray Traversal": scaling the exit distance by
// 1 + 2 * gamma(3) makes the slab test conservative under rounding.
const float kSlabPadding = 1.0000003576;
// Direction components below this are replaced by it (keeping the sign), so
// the reciprocal stays finite and a slab never computes 0 * inf = NaN.
const float kTinyDirection = 1e-30;

// --- The lane's ray -------------------------------------------------------
vec3 ray_origin, ray_dir, ray_inv_dir;
float ray_tmin, closest_t;
uint closest_triangle;
// Watertight test (Woop, Benthin & Wald 2013): the axis of the largest
// direction component becomes z, the others are sheared onto it.
uint shear_kx, shear_ky, shear_kz;
vec3 shear;

void setup_ray(Ray r) {
  ray_origin = vec3(r.ox, r.oy, r.oz);
  ray_dir = vec3(r.dx, r.dy, r.dz);
  ray_tmin = r.tmin;
  closest_t = r.tmax;
  closest_triangle = kInvalidIndex;
  const vec3 safe = mix(ray_dir, mix(vec3(kTinyDirection), vec3(-kTinyDirection), lessThan(ray_dir, vec3(0.0))),
                        lessThan(abs(ray_dir), vec3(kTinyDirection)));
  ray_inv_dir = 1.0 / safe;
  const vec3 a = abs(ray_dir);
  shear_kz = a.x > a.y ? (a.x > a.z ? 0u : 2u) : (a.y > a.z ? 1u : 2u);
  shear_kx = shear_kz == 2u ? 0u : shear_kz + 1u;
  shear_ky = shear_kx == 2u ? 0u : shear_kx + 1u;
  if (ray_dir[shear_kz] < 0.0) {  // keep the winding: swap the other two axes
    const uint k = shear_kx;
    shear_kx = shear_ky;
    shear_ky = k;
  }
  shear = vec3(ray_dir[shear_kx] / ray_dir[shear_kz], ray_dir[shear_ky] / ray_dir[shear_kz], 1.0 / ray_dir[shear_kz]);
}

// Normal of the triangle with edges e0 = v2 - v0, e1 = v0 - v1, e2 = v1 - v2
// whose components come from whichever of e0 x e1, e1 x e2 cancels less (as
// Embree's robust mode does): accurate for slivers, where one fixed pair of
// nearly parallel edges loses most digits.
vec3 stable_normal(vec3 e0, vec3 e1, vec3 e2) {
  precise const vec3 p01 = vec3(e0.z * e1.y, e0.x * e1.z, e0.y * e1.x);
  precise const vec3 p12 = vec3(e1.z * e2.y, e1.x * e2.z, e1.y * e2.x);
  precise const vec3 n01 = vec3(e0.y * e1.z, e0.z * e1.x, e0.x * e1.y) - p01;
  precise const vec3 n12 = vec3(e1.y * e2.z, e1.z * e2.x, e1.x * e2.y) - p12;
  return mix(n12, n01, lessThan(abs(p01), abs(p12)));
}

// Tests triangle `index`, keeping it when `wanted` and closer. Hit or miss is
// decided by the watertight test (Woop, Benthin & Wald 2013: no ray passes
// between triangles sharing an edge); the distance comes from the plane of
// the stable normal, since the watertight test's barycentric distance loses
// up to 1e-3 relative on needle-thin triangles. Called in subgroup-uniform
// control flow; lanes with nothing to test pass index 0.
void intersect_triangle(uint index, bool wanted) {
  // Triangle i is words [9i, 9i + 9): four aligned pairs and the word left
  // over, at the start for odd i and at the end for even i.
  const uint first = 9u * index;
  const bool odd = (first & 1u) != 0u;
  const uint pair = (first + 1u) >> 1u;
  const uvec2 p0 = triangle_pair(pair), p1 = triangle_pair(pair + 1u), p2 = triangle_pair(pair + 2u),
              p3 = triangle_pair(pair + 3u);
  const uint single = triangle_word(odd ? first : first + 8u);
  const vec3 v0 = uintBitsToFloat(odd ? uvec3(single, p0.x, p0.y) : uvec3(p0.x, p0.y, p1.x));
  const vec3 v1 = uintBitsToFloat(odd ? uvec3(p1.x, p1.y, p2.x) : uvec3(p1.y, p2.x, p2.y));
  const vec3 v2 = uintBitsToFloat(odd ? uvec3(p2.y, p3.x, p3.y) : uvec3(p3.x, p3.y, single));
  precise const vec3 a = v0 - ray_origin;
  precise const vec3 b = v1 - ray_origin;
  precise const vec3 c = v2 - ray_origin;
  precise const float ax = a[shear_kx] - shear.x * a[shear_kz], ay = a[shear_ky] - shear.y * a[shear_kz];
  precise const float bx = b[shear_kx] - shear.x * b[shear_kz], by = b[shear_ky] - shear.y * b[shear_kz];
  precise const float cx = c[shear_kx] - shear.x * c[shear_kz], cy = c[shear_ky] - shear.y * c[shear_kz];
  // Edge functions; the same products for an edge shared by two triangles,
  // so a ray through the edge hits at least one of them.
  precise const float u = cx * by - cy * bx;
  precise const float v = ax * cy - ay * cx;
  precise const float w = bx * ay - by * ax;
  const bool outside = (u < 0.0 || v < 0.0 || w < 0.0) && (u > 0.0 || v > 0.0 || w > 0.0);
  precise const float det = u + v + w;
  precise const vec3 n = stable_normal(c - a, a - b, b - c);
  precise const float t = dot(a, n) / dot(ray_dir, n);
  if (wanted && !outside && det != 0.0 && t >= ray_tmin && t < closest_t) {
    closest_t = t;
    closest_triangle = index;
  }
}

// Entry distance of the ray into a child's box, or kInfinity for a miss.
float box_entry(vec3 lo, vec3 hi) {
  const vec3 t0 = (lo - ray_origin) * ray_inv_dir;
  const vec3 t1 = (hi - ray_origin) * ray_inv_dir;
  const vec3 near = min(t0, t1), far = max(t0, t1);
  const float enter = max(max(near.x, near.y), max(near.z, ray_tmin));
  const float leave = min(min(far.x, far.y), far.z) * kSlabPadding;
  return enter <= min(leave, closest_t) ? enter : kInfinity;
}

#endif
