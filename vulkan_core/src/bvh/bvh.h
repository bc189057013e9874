#pragma once
#include <cstdint>
#include <vector>

#include "common/layout.h"
#include "bvh/wide_bvh.h"

namespace wbvh {

// Results of the build stages, in the exact form both the device build and
// the CPU reference produce (see build/README.md), so they compare directly.

struct MortonResult {
  gpu::Aabb centroid_bounds{};
  std::vector<std::uint32_t> codes;  // per triangle, file order
};

struct SortResult {
  std::vector<std::uint32_t> order;  // order[s] = triangle index at sorted position s
};

struct BinaryBvh {
  std::vector<gpu::BinaryNode> nodes;  // 2N-1 nodes: leaves [0, N), internal [N, 2N-1)
  std::uint32_t root = 0;
  std::uint32_t leaf_count = 0;        // N
  std::uint32_t ploc_iterations = 0;   // 0 for LBVH
};

struct CollapseResult {
  std::vector<std::uint32_t> collapsible;  // per binary node: 1 if collapsible
  std::vector<std::uint32_t> prim_count;   // triangles below each binary node
  std::vector<float> cost;                 // SAH cost of each node's subtree
};

}  // namespace wbvh
