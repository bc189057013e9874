#pragma once
#include <cstdint>
#include <filesystem>
#include <vector>

namespace wbvh {

// Writes RGB floats (row 0 = top of the image) as a little-endian PFM, which
// stores rows bottom to top.
void write_pfm(const std::filesystem::path& path, std::uint32_t width, std::uint32_t height,
               const std::vector<float>& rgb);

}  // namespace wbvh
