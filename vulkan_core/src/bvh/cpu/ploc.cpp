#include <algorithm>

#include "bvh/cpu/aabb.h"
#include "bvh/cpu/reference.h"
#include "common/error.h"

namespace wbvh::cpu {
namespace {

// The README's strict order of candidate pairs at equal area: closer
// positions first, then pairs whose lower position is even, then the lower
// position. (Runs of identical boxes then pair up (0,1), (2,3), ...)
bool better_pair(float area, std::size_t lo, std::size_t hi, float best_area, std::size_t best_lo,
                 std::size_t best_hi) {
  if (area != best_area) return area < best_area;
  if (hi - lo != best_hi - best_lo) return hi - lo < best_hi - best_lo;
  if ((lo & 1) != (best_lo & 1)) return (lo & 1) == 0;
  return lo < best_lo;
}

// nn[i] for every position of the cluster list (README step 1). Each pair
// within the radius is evaluated once, for both of its ends.
void nearest_neighbours(const std::vector<gpu::Aabb>& boxes, std::uint32_t radius,
                        std::vector<std::uint32_t>& nn, std::vector<float>& best) {
  const std::size_t m = boxes.size();
  nn.assign(m, gpu::kInvalidIndex);
  best.assign(m, 0.0f);
  auto offer = [&](std::size_t to, std::size_t other, float a) {
    const std::size_t lo = std::min(to, other), hi = std::max(to, other);
    if (nn[to] != gpu::kInvalidIndex &&
        !better_pair(a, lo, hi, best[to], std::min<std::size_t>(to, nn[to]), std::max<std::size_t>(to, nn[to])))
      return;
    nn[to] = static_cast<std::uint32_t>(other);
    best[to] = a;
  };
  for (std::size_t i = 0; i < m; ++i) {
    const std::size_t last = std::min(m - 1, i + radius);
    for (std::size_t j = i + 1; j <= last; ++j) {
      const float a = area(box_union(boxes[i], boxes[j]));
      offer(i, j, a);
      offer(j, i, a);
    }
  }
}

}  // namespace

BinaryBvh build_ploc(std::span<const gpu::Triangle> triangles, const SortResult& sort,
                     std::uint32_t radius) {
  if (radius == 0) throw Error("PLOC++ radius must be at least 1");
  const std::uint32_t n = static_cast<std::uint32_t>(triangles.size());
  BinaryBvh bvh;
  bvh.leaf_count = n;
  bvh.nodes.resize(2 * std::size_t{n} - 1);

  // The cluster list C and, beside it, each cluster's box.
  std::vector<std::uint32_t> clusters(n);
  std::vector<gpu::Aabb> boxes(n);
  for (std::uint32_t s = 0; s < n; ++s) {
    const std::uint32_t t = sort.order[s];
    boxes[s] = triangle_box(triangles[t]);
    bvh.nodes[s] = make_node(boxes[s], t, gpu::kInvalidIndex);
    clusters[s] = s;
  }

  std::uint32_t next = n;
  std::vector<std::uint32_t> nn;
  std::vector<float> best;
  std::vector<std::uint32_t> next_clusters;
  std::vector<gpu::Aabb> next_boxes;
  while (clusters.size() > 1) {
    nearest_neighbours(boxes, radius, nn, best);
    next_clusters.clear();
    next_boxes.clear();
    for (std::uint32_t i = 0; i < clusters.size(); ++i) {
      const std::uint32_t j = nn[i];
      const bool merges = nn[j] == i;
      if (merges && j < i) continue;  // removed: its partner i' = j created the node
      if (merges) {
        const gpu::Aabb merged = box_union(boxes[i], boxes[j]);
        bvh.nodes[next] = make_node(merged, clusters[i], clusters[j]);
        next_clusters.push_back(next++);
        next_boxes.push_back(merged);
      } else {
        next_clusters.push_back(clusters[i]);
        next_boxes.push_back(boxes[i]);
      }
    }
    // Only NaN areas can break the strict order that guarantees a merge.
    if (next_clusters.size() == clusters.size()) {
      throw Error("PLOC++ made no merge in an iteration: the mesh has non-finite coordinates");
    }
    clusters.swap(next_clusters);
    boxes.swap(next_boxes);
    ++bvh.ploc_iterations;
  }
  bvh.root = clusters.front();
  return bvh;
}

}  // namespace wbvh::cpu
