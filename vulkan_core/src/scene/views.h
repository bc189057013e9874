#pragma once
#include <array>
#include <filesystem>
#include <string>
#include <vector>

namespace wbvh {

// One pinhole camera of a views file.
struct View {
  std::string name;  // [A-Za-z0-9_-]+, unique in its file (names image files)
  std::array<float, 3> position{};
  std::array<float, 3> look_at{};
  std::array<float, 3> up{};
  float fov_y_deg = 60.0f;  // vertical field of view, in (0, 180)
};

// Reads {"views": [{"name", "position": [x,y,z], "look_at": [..], "up": [..],
// "fov_y_deg": f}, ...]}: every field required, no others allowed. Any problem
// throws wbvh::Error naming the file and the field (e.g. "views[2].up").
std::vector<View> load_views(const std::filesystem::path& path);

// The same format, for tests and tools that make their own cameras.
void write_views(const std::filesystem::path& path, const std::vector<View>& views);

}  // namespace wbvh
