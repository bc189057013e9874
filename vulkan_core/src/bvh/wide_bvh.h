#pragma once
#include <bit>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "common/layout.h"

namespace wbvh {

// The wide BVH as the build leaves it (full nodes, layout.h), with the host
// reader of its child slots that the checker, the statistics and the
// quantizer share.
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
  std::uint32_t child_count(std::uint32_t node) const { return word(node, gpu::kWideCountWord); }
  gpu::Aabb child_box(std::uint32_t node, std::uint32_t c) const {
    auto f = [&](std::size_t first, std::size_t axis) {
      return std::bit_cast<float>(word(node, slot_word(c) + first + axis));
    };
    return {f(gpu::kChildMinWord, 0), f(gpu::kChildMinWord, 1), f(gpu::kChildMinWord, 2),
            f(gpu::kChildMaxWord, 0), f(gpu::kChildMaxWord, 1), f(gpu::kChildMaxWord, 2)};
  }
  std::uint32_t child_ref(std::uint32_t node, std::uint32_t c) const { return word(node, slot_word(c) + gpu::kChildRefWord); }

 private:
  static std::size_t slot_word(std::uint32_t c) { return gpu::kWideHeaderWords + std::size_t{c} * gpu::kWideChildWords; }
};

}  // namespace wbvh
