#pragma once
#include <array>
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

// One axis of a node's child boxes on a power-of-two grid anchored at
// `origin` (the children's lowest plane; `top` their highest): the biased
// exponent of the smallest step whose decoded planes contain every child
// [lo[c], hi[c]], and each child's grid coordinates. Shared by the quantized
// and the CWBVH encoders; throws naming `node` beyond float range.
struct QuantizedAxis {
  std::uint32_t exponent = 0;
  std::array<std::uint32_t, 8> lo{}, hi{};
};
QuantizedAxis quantize_axis(std::span<const float> lo, std::span<const float> hi, float origin, float top,
                            std::uint32_t node);
// The grid step 2^(e-127) of a biased exponent e in [1, 254] (a normal
// float), and a grid coordinate decoded as the traversal does.
float step_of(std::uint32_t biased);
float decode(std::uint32_t q, float step, float origin);

// Child `child` of quantized node `node` as the traversal decodes it.
gpu::Aabb decode_quantized_box(std::span<const std::uint32_t> words, std::uint32_t arity, std::uint32_t node,
                               std::uint32_t child);

}  // namespace wbvh
