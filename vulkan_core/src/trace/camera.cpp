#include "trace/camera.h"

#include <cmath>
#include <numbers>

namespace wbvh {
namespace {

using Vec = std::array<double, 3>;
Vec sub(const std::array<float, 3>& a, const std::array<float, 3>& b) {
  return {double(a[0]) - b[0], double(a[1]) - b[1], double(a[2]) - b[2]};
}
Vec cross(const Vec& a, const Vec& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
Vec normalized(const Vec& v) {
  const double l = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
  return {v[0] / l, v[1] / l, v[2] / l};
}
std::array<float, 3> to_float(const Vec& v) { return {float(v[0]), float(v[1]), float(v[2])}; }

}  // namespace

CameraFrame camera_frame(const View& view, Extent2 resolution) {
  const Vec forward = normalized(sub(view.look_at, view.position));
  const Vec right = normalized(cross(forward, {view.up[0], view.up[1], view.up[2]}));
  const Vec up = cross(right, forward);
  const double half_h = std::tan(view.fov_y_deg * std::numbers::pi / 360.0);
  const double half_w = half_h * resolution.x / resolution.y;
  CameraFrame f;
  f.origin = view.position;
  Vec corner, step_right, step_down;
  for (int k = 0; k < 3; ++k) {
    corner[k] = forward[k] - right[k] * half_w + up[k] * half_h;
    step_right[k] = right[k] * (2.0 * half_w / resolution.x);
    step_down[k] = -up[k] * (2.0 * half_h / resolution.y);
  }
  f.corner = to_float(corner);
  f.right = to_float(step_right);
  f.down = to_float(step_down);
  return f;
}

}  // namespace wbvh
