#pragma once
#include <cstdint>
#include <vector>

#include "bvh/bvh.h"

namespace wbvh::cpu {

// Node indices of a well-formed binary BVH, every child before its parent
// (left subtree, right subtree, node), for bottom-up passes over trees whose
// numbering does not already order children first (LBVH).
std::vector<std::uint32_t> postorder(const BinaryBvh& bvh);

}  // namespace wbvh::cpu
