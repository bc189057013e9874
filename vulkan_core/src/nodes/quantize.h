#pragma once
#include <cstdint>
#include <span>
#include <vector>

#include "bvh/bvh.h"
#include "common/layout.h"

namespace wbvh {

// The nodes of `bvh` in the quantized layout (common/layout.h), node for node
// and child for child: same tree, same references, same triangle order. Each
// axis gets the smallest power-of-two step whose 255 steps span the node, and
// every plane is then moved outwards until its decoded value (the float fma
// the traversal computes) contains the child's box. Deterministic.
std::vector<std::uint32_t> quantize_nodes(const WideBvh& bvh);

// Child `child` of quantized node `node` as the traversal decodes it.
gpu::Aabb decode_quantized_box(std::span<const std::uint32_t> words, std::uint32_t arity, std::uint32_t node,
                               std::uint32_t child);

}  // namespace wbvh
