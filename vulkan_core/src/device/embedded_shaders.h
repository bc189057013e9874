#pragma once
#include <cstdint>
#include <span>
#include <string_view>

namespace wbvh {
// One compiled compute shader, keyed by its path under shaders/ without the
// extension, e.g. "bvh/morton".
struct EmbeddedShader {
  std::string_view name;
  std::span<const std::uint32_t> spirv;
};
std::span<const EmbeddedShader> embedded_shaders();
}  // namespace wbvh
