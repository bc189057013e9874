#pragma once
#include <cstdint>
#include <nlohmann/json.hpp>
#include <vector>

#include "bvh/bvh.h"

namespace wbvh {

// Quality and size of one built BVH, computed in double from the final
// buffers (definitions in bvh/README.md, "Statistics").
struct BvhStats {
  std::uint32_t arity = 0;
  std::uint64_t internal_nodes = 0;  // wide nodes
  std::uint64_t leaves = 0;          // leaf children
  std::uint64_t triangles = 0;
  double avg_children_per_node = 0;
  double avg_prims_per_leaf = 0;
  std::vector<std::uint64_t> leaf_size_histogram;  // [size] = leaves of that size, 0..15
  std::uint32_t max_leaf_depth = 0;  // a leaf child of the root has depth 1
  double avg_leaf_depth = 0;
  double sah_cost = 0;         // wide tree, normalized by the root's area
  double binary_sah_cost = 0;  // collapsed binary tree, normalized likewise
  std::uint64_t node_bytes = 0;
  std::uint64_t triangle_bytes = 0;
};

// `wide` must pass check_wide_bvh; `binary` and `collapsed` are the tree it
// was converted from and ct the traversal, ci the per-triangle cost.
BvhStats compute_stats(const WideBvh& wide, const BinaryBvh& binary,
                       const CollapseResult& collapsed, float ct, float ci);

nlohmann::ordered_json to_json(const BvhStats& stats);

// SAH cost of a collapsed binary tree alone, normalized by its root's area
// (BvhStats::binary_sah_cost; also used for trees of other builders).
double binary_sah_cost(const BinaryBvh& binary, const CollapseResult& collapsed, float ct,
                       float ci);

}  // namespace wbvh
