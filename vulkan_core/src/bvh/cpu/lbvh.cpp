#include <algorithm>
#include <bit>
#include <utility>

#include "bvh/cpu/aabb.h"
#include "bvh/cpu/postorder.h"
#include "bvh/cpu/reference.h"

namespace wbvh::cpu {
namespace {

// Karras 2012 over the unique keys (code << 32) | sorted position.
class KarrasSplits {
 public:
  explicit KarrasSplits(std::vector<std::uint64_t> keys) : keys_(std::move(keys)) {}

  // Leading common bits of keys i and j; -1 when j is outside [0, N).
  int delta(std::int64_t i, std::int64_t j) const {
    if (j < 0 || j >= static_cast<std::int64_t>(keys_.size())) return -1;
    return std::countl_zero(keys_[i] ^ keys_[j]);
  }

  // Children (as node indices) of internal node N + i, Karras' Figure 4.
  std::pair<std::uint32_t, std::uint32_t> children(std::int64_t i) const {
    const std::int64_t n = static_cast<std::int64_t>(keys_.size());
    const std::int64_t d = delta(i, i + 1) > delta(i, i - 1) ? 1 : -1;
    const int delta_min = delta(i, i - d);
    std::int64_t l_max = 2;
    while (delta(i, i + l_max * d) > delta_min) l_max *= 2;
    std::int64_t l = 0;
    for (std::int64_t t = l_max / 2; t >= 1; t /= 2) {
      if (delta(i, i + (l + t) * d) > delta_min) l += t;
    }
    const std::int64_t j = i + l * d;
    const int delta_node = delta(i, j);
    std::int64_t s = 0;
    std::int64_t t = l;
    do {  // t = ceil(l/2), ceil(l/4), ..., 1
      t = (t + 1) / 2;
      if (delta(i, i + (s + t) * d) > delta_node) s += t;
    } while (t > 1);
    const std::int64_t gamma = i + s * d + std::min<std::int64_t>(d, 0);
    const auto left = static_cast<std::uint32_t>(std::min(i, j) == gamma ? gamma : n + gamma);
    const auto right =
        static_cast<std::uint32_t>(std::max(i, j) == gamma + 1 ? gamma + 1 : n + gamma + 1);
    return {left, right};
  }

 private:
  std::vector<std::uint64_t> keys_;
};

}  // namespace

BinaryBvh build_lbvh(std::span<const gpu::Triangle> triangles, const MortonResult& morton,
                     const SortResult& sort) {
  const std::uint32_t n = static_cast<std::uint32_t>(triangles.size());
  BinaryBvh bvh;
  bvh.leaf_count = n;
  bvh.nodes.resize(2 * std::size_t{n} - 1);
  std::vector<std::uint64_t> keys(n);
  for (std::uint32_t s = 0; s < n; ++s) {
    const std::uint32_t t = sort.order[s];
    bvh.nodes[s] = make_node(triangle_box(triangles[t]), t, gpu::kInvalidIndex);
    keys[s] = (std::uint64_t{morton.codes[t]} << 32) | s;
  }
  const KarrasSplits splits(std::move(keys));
  for (std::uint32_t i = 0; i + 1 < n; ++i) {
    const auto [left, right] = splits.children(i);
    bvh.nodes[n + i].left = left;
    bvh.nodes[n + i].right = right;
  }
  bvh.root = n == 1 ? 0 : n;
  for (std::uint32_t node : postorder(bvh)) {
    gpu::BinaryNode& b = bvh.nodes[node];
    if (node >= n) {
      b = make_node(box_union(node_box(bvh.nodes[b.left]), node_box(bvh.nodes[b.right])), b.left,
                    b.right);
    }
  }
  return bvh;
}

}  // namespace wbvh::cpu
