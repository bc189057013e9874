#pragma once
#include <cstdint>
#include <span>
#include <vector>

#include "common/layout.h"

namespace wbvh {

// Embree 3's own BVH build of the same triangles, the speed anchor of the
// build benchmark: milliseconds of rtcCommitScene per repetition (geometry
// set-up excluded), with `threads` worker threads.
std::vector<double> time_embree_build(std::span<const gpu::Triangle> triangles, std::uint32_t threads,
                                      std::uint32_t repetitions);

}  // namespace wbvh
