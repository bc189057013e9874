#pragma once
#include <cstdint>
#include <optional>
#include <span>
#include <string>

#include "bvh/bvh.h"
#include "common/layout.h"

namespace wbvh {

// Structural validators of built BVHs. Each returns the first violation found,
// naming the node (and child slot) and the triangle involved, or nullopt.

// Leaves [0, N) hold each triangle of `triangles` exactly once (leaf box
// contains it); internal nodes [N, 2N-1) form one tree under `root` in which
// every node except the root is referenced exactly once and every box
// contains its children's boxes.
std::optional<std::string> check_binary_bvh(const BinaryBvh& bvh,
                                            std::span<const gpu::Triangle> triangles);

// The layout of layout.h: every original triangle in exactly one leaf
// (triangles[t] == original_triangles[triangle_ids[t]]), every child box
// containing its subtree, 1..arity children per node with unused slots zero,
// leaves of 1..max_leaf_size triangles, internal refs in range, every node
// except the root (0) referenced exactly once, the internal children of a node
// numbered consecutively in slot order.
std::optional<std::string> check_wide_bvh(const WideBvh& bvh,
                                          std::span<const gpu::Triangle> original_triangles,
                                          std::uint32_t max_leaf_size);

}  // namespace wbvh
