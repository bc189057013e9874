#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>

#include "trace/camera.h"
#include "trace/image.h"

namespace wbvh {
namespace {

TEST(Camera, CentreRayLooksAtTheTargetAndCornersSpanTheFieldOfView) {
  const View view{"v", {1, 2, 3}, {1, 2, -7}, {0, 1, 0}, 90.0f};
  const CameraFrame f = camera_frame(view, {200, 100});
  // Direction through the image centre: corner + 100 * right + 50 * down.
  float centre[3];
  for (int k = 0; k < 3; ++k) centre[k] = f.corner[k] + 100 * f.right[k] + 50 * f.down[k];
  EXPECT_NEAR(centre[0], 0.0f, 1e-6f);
  EXPECT_NEAR(centre[1], 0.0f, 1e-6f);
  EXPECT_NEAR(centre[2], -1.0f, 1e-6f);
  // 90 degrees vertically: the top edge is 45 degrees up; aspect 2 doubles the width.
  EXPECT_NEAR(f.corner[1], 1.0f, 1e-6f);
  EXPECT_NEAR(f.corner[0], -2.0f, 1e-6f);
  EXPECT_NEAR(f.down[1] * 100, -2.0f, 1e-5f);
  EXPECT_NEAR(f.right[0] * 200, 4.0f, 1e-5f);
  EXPECT_EQ(f.origin, view.position);
}

TEST(Image, PfmIsLittleEndianBottomRowFirst) {
  const auto path = std::filesystem::path(::testing::TempDir()) / "image.pfm";
  std::vector<float> rgb(2 * 3 * 3);
  for (std::size_t i = 0; i < rgb.size(); ++i) rgb[i] = static_cast<float>(i);
  write_pfm(path, 2, 3, rgb);
  std::ifstream in(path, std::ios::binary);
  const std::string bytes{std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
  const std::string header = "PF\n2 3\n-1.0\n";
  ASSERT_EQ(bytes.substr(0, header.size()), header);
  ASSERT_EQ(bytes.size(), header.size() + rgb.size() * 4);
  float first[6];
  std::memcpy(first, bytes.data() + header.size(), sizeof(first));
  EXPECT_EQ(first[0], 12.0f);  // row 2 (the bottom) comes first
  EXPECT_EQ(first[5], 17.0f);
  EXPECT_THROW(write_pfm(path, 3, 3, rgb), std::exception);
}

}  // namespace
}  // namespace wbvh
