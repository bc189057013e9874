#include "bvh/stats.h"

#include <algorithm>
#include <utility>

#include "bvh/cpu/aabb.h"

namespace wbvh {
namespace {

using cpu::area_double;

// A degenerate scene (root area 0) has every area 0: report cost 0.
double normalized(double sum, double root_area) { return root_area > 0 ? sum / root_area : 0.0; }

}  // namespace

double binary_sah_cost(const BinaryBvh& binary, const CollapseResult& collapsed, float ct,
                       float ci) {
  // c_t * A over openable nodes plus c_i * A * P over the BVH leaves.
  double sum = 0;
  std::vector<std::uint32_t> stack{binary.root};
  while (!stack.empty()) {
    const std::uint32_t node = stack.back();
    stack.pop_back();
    const gpu::BinaryNode& b = binary.nodes[node];
    const double a = area_double(cpu::node_box(b));
    if (collapsed.collapsible[node]) {
      sum += double{ci} * a * collapsed.prim_count[node];
    } else {
      sum += double{ct} * a;
      stack.push_back(b.left);
      stack.push_back(b.right);
    }
  }
  return normalized(sum, area_double(cpu::node_box(binary.nodes[binary.root])));
}

BvhStats compute_stats(const WideBvh& wide, const BinaryBvh& binary,
                       const CollapseResult& collapsed, float ct, float ci) {
  BvhStats s;
  s.arity = wide.arity;
  s.internal_nodes = wide.node_count;
  s.triangles = wide.triangles.size();
  s.leaf_size_histogram.assign(gpu::kMaxLeafSize + 1, 0);
  s.node_bytes = std::uint64_t{wide.node_count} * gpu::wide_node_bytes(wide.arity);
  s.triangle_bytes = wide.triangles.size() * sizeof(gpu::Triangle);

  // Breadth-first from the root (depth 0), so each node's depth is known
  // before its children's.
  std::vector<std::pair<std::uint32_t, std::uint32_t>> queue{{0, 0}};  // (node, depth)
  std::uint64_t children = 0;
  double depth_sum = 0;
  double sah_sum = 0;
  double root_area = 0;
  for (std::size_t q = 0; q < queue.size(); ++q) {
    const auto [node, depth] = queue[q];
    const std::uint32_t count = wide.child_count(node);
    children += count;
    gpu::Aabb bounds = cpu::kEmptyAabb;
    for (std::uint32_t c = 0; c < count; ++c) {
      const gpu::Aabb box = wide.child_box(node, c);
      bounds = cpu::box_union(bounds, box);
      const std::uint32_t ref = wide.child_ref(node, c);
      if (!(ref & gpu::kLeafFlag)) {
        queue.emplace_back(ref, depth + 1);
        continue;
      }
      const std::uint32_t size = (ref >> gpu::kLeafCountShift) & gpu::kLeafCountMask;
      ++s.leaves;
      ++s.leaf_size_histogram[size];
      s.max_leaf_depth = std::max(s.max_leaf_depth, depth + 1);
      depth_sum += depth + 1;
      sah_sum += double{ci} * area_double(box) * size;
    }
    // A wide node's box is the union of its children's, the root's included.
    const double node_area = area_double(bounds);
    if (node == 0) root_area = node_area;
    sah_sum += double{ct} * node_area;
  }
  s.avg_children_per_node = double(children) / double(wide.node_count);
  s.avg_prims_per_leaf = double(s.triangles) / double(s.leaves);
  s.avg_leaf_depth = depth_sum / double(s.leaves);
  s.sah_cost = normalized(sah_sum, root_area);
  s.binary_sah_cost = binary_sah_cost(binary, collapsed, ct, ci);
  return s;
}

nlohmann::ordered_json to_json(const BvhStats& s) {
  return {
      {"arity", s.arity},
      {"internal_nodes", s.internal_nodes},
      {"leaves", s.leaves},
      {"triangles", s.triangles},
      {"avg_children_per_node", s.avg_children_per_node},
      {"avg_prims_per_leaf", s.avg_prims_per_leaf},
      {"leaf_size_histogram", s.leaf_size_histogram},
      {"max_leaf_depth", s.max_leaf_depth},
      {"avg_leaf_depth", s.avg_leaf_depth},
      {"sah_cost", s.sah_cost},
      {"binary_sah_cost", s.binary_sah_cost},
      {"node_bytes", s.node_bytes},
      {"triangle_bytes", s.triangle_bytes},
  };
}

}  // namespace wbvh
