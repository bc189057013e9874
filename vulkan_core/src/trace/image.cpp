#include "trace/image.h"

#include <bit>
#include <fstream>
#include <string>

#include "common/error.h"

namespace wbvh {

static_assert(std::endian::native == std::endian::little, "PFM with scale -1 is little-endian");

void write_pfm(const std::filesystem::path& path, std::uint32_t width, std::uint32_t height,
               const std::vector<float>& rgb) {
  if (rgb.size() != std::size_t{width} * height * 3) throw Error("internal: image size does not match its resolution");
  std::ofstream out(path, std::ios::binary);
  if (!out) throw Error(path.string() + ": cannot create the image file");
  const std::string header = "PF\n" + std::to_string(width) + " " + std::to_string(height) + "\n-1.0\n";
  out.write(header.data(), static_cast<std::streamsize>(header.size()));
  for (std::uint32_t row = height; row-- > 0;)
    out.write(reinterpret_cast<const char*>(rgb.data() + std::size_t{row} * width * 3),
              static_cast<std::streamsize>(std::size_t{width} * 3 * sizeof(float)));
  if (!out) throw Error(path.string() + ": writing the image failed");
}

}  // namespace wbvh
