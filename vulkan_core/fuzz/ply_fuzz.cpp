// libFuzzer target: load_ply on arbitrary bytes either returns a mesh that
// holds what the PLY reader promises or throws wbvh::Error; anything else
// (a crash, a sanitizer report, another exception) is a finding.
#include <cmath>
#include <cstdint>
#include <cstdlib>

#include "common/error.h"
#include "in_memory_file.h"
#include "scene/ply.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const InMemoryFile file;
  try {
    const wbvh::Mesh mesh = wbvh::load_ply(file.write(data, size));
    if (mesh.triangles.empty() || mesh.sha256.size() != 64) std::abort();
    for (const auto& t : mesh.triangles)
      for (const float* v = &t.v0x; v < &t.v0x + 9; ++v)
        if (!std::isfinite(*v)) std::abort();
  } catch (const wbvh::Error&) {
  }
  return 0;
}
