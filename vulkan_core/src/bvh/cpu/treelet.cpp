#include <array>
#include <bit>
#include <limits>
#include <utility>

#include "bvh/cpu/aabb.h"
#include "bvh/cpu/postorder.h"
#include "bvh/cpu/reference.h"
#include "bvh/params.h"

namespace wbvh::cpu {
namespace {

constexpr std::uint32_t kLeaves = WBVH_TREELET_MAX_LEAVES;
constexpr std::uint32_t kSubsets = 1u << kLeaves;

class TreeletOptimizer {
 public:
  TreeletOptimizer(BinaryBvh& bvh, std::uint32_t leaves, std::uint32_t min_triangles)
      : bvh_(bvh), leaves_(leaves), min_triangles_(min_triangles), triangles_(bvh.nodes.size(), 1) {}

  void run() {
    // Children before parents: every node below the one restructured is final.
    for (std::uint32_t node : postorder(bvh_)) {
      if (node < bvh_.leaf_count) continue;
      const gpu::BinaryNode& b = bvh_.nodes[node];
      triangles_[node] = triangles_[b.left] + triangles_[b.right];  // the same after restructuring below
      if (triangles_[node] >= min_triangles_) restructure(node);
    }
  }

 private:
  gpu::Aabb box(std::uint32_t node) const { return node_box(bvh_.nodes[node]); }

  // README "Treelet restructuring": the treelet's entries and the internal
  // nodes it opened, the cheapest topology over the entries by dynamic
  // programming, and a rebuild from the same internal nodes where cheaper.
  void restructure(std::uint32_t root) {
    std::array<std::uint32_t, kLeaves> entries{bvh_.nodes[root].left, bvh_.nodes[root].right};
    std::array<std::uint32_t, kLeaves - 1> internals{root};
    std::uint32_t k = 2;
    while (k < leaves_) {
      std::uint32_t largest = k;
      float largest_area = 0.0f;
      for (std::uint32_t p = 0; p < k; ++p) {
        if (entries[p] < bvh_.leaf_count) continue;
        const float a = area(box(entries[p]));
        if (largest == k || a > largest_area) {
          largest = p;
          largest_area = a;
        }
      }
      if (largest == k) break;
      const std::uint32_t opened = entries[largest];
      internals[k - 1] = opened;
      entries[largest] = bvh_.nodes[opened].left;
      entries[k++] = bvh_.nodes[opened].right;
    }
    if (k < 3) return;

    const std::uint32_t full = (1u << k) - 1;
    std::array<float, kSubsets> best;
    std::array<std::uint32_t, kSubsets> split{};
    for (std::uint32_t i = 0; i < k; ++i) best[1u << i] = 0.0f;
    for (std::uint32_t s = 3; s <= full; ++s) {
      if ((s & (s - 1)) == 0) continue;
      // q holds the lowest entry of s; decreasing q, the first minimum.
      const std::uint32_t lowest = s & (~s + 1), rest = s ^ lowest;
      float cheapest = std::numeric_limits<float>::infinity();
      for (std::uint32_t r = rest;;) {
        r = (r - 1) & rest;
        const std::uint32_t q = r | lowest;
        const float c = best[q] + best[s ^ q];
        if (c < cheapest) {
          cheapest = c;
          split[s] = q;
        }
        if (r == 0) break;
      }
      best[s] = area(subset_box(entries, s)) + cheapest;
    }
    float built = 0.0f;  // the treelet's internal areas as it stands
    for (std::uint32_t i = 0; i + 1 < k; ++i) built += area(box(internals[i]));
    if (!(best[full] < built)) return;

    // Breadth-first from the root: (subset, node) pairs, children in order.
    std::array<std::pair<std::uint32_t, std::uint32_t>, kLeaves - 1> queue{{{full, root}}};
    std::uint32_t queued = 1, used = 1;
    for (std::uint32_t front = 0; front < queued; ++front) {
      const auto [s, node] = queue[front];
      const std::uint32_t parts[2] = {split[s], s ^ split[s]};
      std::uint32_t children[2];
      for (int c = 0; c < 2; ++c) {
        if ((parts[c] & (parts[c] - 1)) == 0) {
          children[c] = entries[std::countr_zero(parts[c])];
        } else {
          children[c] = internals[used++];
          queue[queued++] = {parts[c], children[c]};
        }
      }
      bvh_.nodes[node] = make_node(box(node), children[0], children[1]);
    }
    // Boxes bottom-up: the queue reversed has children first.
    for (std::uint32_t i = queued; i-- > 0;) {
      const std::uint32_t node = queue[i].second;
      const gpu::BinaryNode& b = bvh_.nodes[node];
      bvh_.nodes[node] = make_node(box_union(box(b.left), box(b.right)), b.left, b.right);
    }
  }

  gpu::Aabb subset_box(const std::array<std::uint32_t, kLeaves>& entries, std::uint32_t s) const {
    gpu::Aabb u = kEmptyAabb;
    for (std::uint32_t i = 0; s != 0; ++i, s >>= 1)
      if (s & 1u) u = box_union(u, box(entries[i]));
    return u;
  }

  BinaryBvh& bvh_;
  std::uint32_t leaves_, min_triangles_;
  std::vector<std::uint32_t> triangles_;  // below each node
};

}  // namespace

void restructure_treelets(BinaryBvh& bvh, std::uint32_t leaves, std::uint32_t min_triangles) {
  if (leaves >= 3) TreeletOptimizer(bvh, leaves, min_triangles).run();
}

}  // namespace wbvh::cpu
