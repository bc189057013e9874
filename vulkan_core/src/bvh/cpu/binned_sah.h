#pragma once
#include <span>

#include "bvh/bvh.h"
#include "common/layout.h"

namespace wbvh::cpu {

// Baseline for the quality of PLOC++: classic top-down binned SAH (32
// centroid bins per axis) split all the way down to single triangles, so that
// the same collapse() and cost definitions apply to it. Leaves [0, N) are the
// triangles in the builder's final order, internal nodes [N, 2N-1), root N.
// The split minimizes A_L*N_L + A_R*N_R, which is the SAH whatever c_t, c_i.
BinaryBvh build_binned_sah(std::span<const gpu::Triangle> triangles);

}  // namespace wbvh::cpu
