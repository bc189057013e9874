#pragma once
#include <array>

#include "scene/views.h"
#include "params/trace_config.h"

namespace wbvh {

// A pinhole camera as the kernels use it: the (unnormalized) direction
// through pixel (x, y) + jitter is corner + (x + jx) * right + (y + jy) * down,
// row 0 at the top of the image.
struct CameraFrame {
  std::array<float, 3> origin, corner, right, down;
};

CameraFrame camera_frame(const View& view, Extent2 resolution);

}  // namespace wbvh
