#pragma once
#include <bit>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "common/layout.h"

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

struct WideBvh {
  std::uint32_t arity = 0;
  std::uint32_t node_count = 0;
  std::vector<std::uint32_t> nodes;        // node_count * wide_node_words(arity) words
  std::vector<gpu::Triangle> triangles;    // reordered so every leaf is a contiguous range
  std::vector<std::uint32_t> triangle_ids; // original index of each reordered triangle

  // Word `w` of node `node`, and the fields of its child slot `c` (layout.h);
  // unchecked: callers index within node_count and arity.
  std::uint32_t word(std::uint32_t node, std::size_t w) const {
    return nodes[std::size_t{node} * gpu::wide_node_words(arity) + w];
  }
  std::uint32_t child_count(std::uint32_t node) const { return word(node, 0); }
  gpu::Aabb child_box(std::uint32_t node, std::uint32_t c) const {
    auto f = [&](std::size_t i) { return std::bit_cast<float>(word(node, slot_word(c) + i)); };
    return {f(0), f(1), f(2), f(3), f(4), f(5)};
  }
  std::uint32_t child_ref(std::uint32_t node, std::uint32_t c) const { return word(node, slot_word(c) + 6); }

 private:
  static std::size_t slot_word(std::uint32_t c) { return gpu::kWideHeaderWords + std::size_t{c} * gpu::kWideChildWords; }
};

}  // namespace wbvh
