#pragma once
#include <cstddef>
#include <string>
#include <vector>

#include "common/layout.h"

namespace wbvh {

// A triangle soup as the core consumes it (see ply.h for the reader).
struct Mesh {
  std::string path;
  std::string sha256;                    // of the file's bytes, lowercase hex
  std::vector<gpu::Triangle> triangles;  // in file order, polygons fan-triangulated
  std::size_t degenerate = 0;            // zero-area triangles (kept)
  gpu::Aabb bounds{};                    // of all referenced vertices
};

}  // namespace wbvh
