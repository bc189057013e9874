#pragma once
#include <filesystem>
#include <vector>

#include "common/layout.h"
#include "scene/mesh.h"

namespace wbvh {

// Reads a binary little-endian PLY triangle mesh: element `vertex` with float
// x y z (other scalar vertex properties are skipped), element `face` with a
// list `vertex_indices` (or `vertex_index`) of int/uint indices (other scalar
// face properties are skipped); polygons are fan-triangulated. Other
// fixed-size elements are skipped. Any malformed input (truncation, trailing
// bytes, out-of-range index, non-finite coordinate, no faces, ...) throws
// wbvh::Error naming the file and the offending element.
Mesh load_ply(const std::filesystem::path& path);

// Writes a binary little-endian PLY with three unshared vertices per triangle.
void write_ply(const std::filesystem::path& path, const std::vector<gpu::Triangle>& triangles);

}  // namespace wbvh
