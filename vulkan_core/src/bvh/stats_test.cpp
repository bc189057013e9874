#include "bvh/stats.h"

#include <gtest/gtest.h>

#include "../../tests/procedural_meshes.h"
#include "bvh/cpu/aabb.h"
#include "bvh/cpu/reference.h"

namespace wbvh {
namespace {

// Leaves [0,1] [1,2] [10,11] [15,16] (area 3 each); PLOC pairs them into
// node 4 = [0,2] (area 5) and node 5 = [10,16] (13) under root [0,16] (33).
// With ct = ci = 1 node 4 becomes a leaf of 2 (see CpuCollapse.HandBuiltCosts).
struct HandTree {
  std::vector<gpu::Triangle> triangles{test::box_triangle(0, 1), test::box_triangle(1, 2),
                                       test::box_triangle(10, 11), test::box_triangle(15, 16)};
  BinaryBvh binary =
      cpu::build_ploc(triangles, cpu::sort_by_code(cpu::compute_morton(triangles).codes), 16);
  CollapseResult collapsed = cpu::collapse(binary, 1.0f, 1.0f, 15);
};

TEST(Stats, HandComputedFourWide) {
  const HandTree t;
  const BvhStats s =
      compute_stats(cpu::widen(t.binary, t.collapsed, t.triangles, 4), t.binary, t.collapsed, 1, 1);
  // One wide node [leaf(4), leaf 2, leaf 3]: (33 + 5*2 + 3 + 3) / 33.
  EXPECT_DOUBLE_EQ(s.sah_cost, 49.0 / 33.0);
  // Collapsed binary tree: root and node 5 internal, same leaves: 62 / 33.
  EXPECT_DOUBLE_EQ(s.binary_sah_cost, 62.0 / 33.0);
  EXPECT_EQ(s.internal_nodes, 1u);
  EXPECT_EQ(s.leaves, 3u);
  EXPECT_DOUBLE_EQ(s.avg_children_per_node, 3.0);
  EXPECT_DOUBLE_EQ(s.avg_prims_per_leaf, 4.0 / 3.0);
  EXPECT_EQ(s.leaf_size_histogram, (std::vector<std::uint64_t>{0, 2, 1, 0, 0, 0, 0, 0, 0, 0, 0,
                                                               0, 0, 0, 0, 0}));
  EXPECT_EQ(s.max_leaf_depth, 1u);
  EXPECT_DOUBLE_EQ(s.avg_leaf_depth, 1.0);
  EXPECT_EQ(s.node_bytes, 120u);
  EXPECT_EQ(s.triangle_bytes, 144u);
}

TEST(Stats, BinaryWideTreeCostsTheSameAsTheCollapsedTree) {
  const HandTree t;
  const BvhStats s =
      compute_stats(cpu::widen(t.binary, t.collapsed, t.triangles, 2), t.binary, t.collapsed, 1, 1);
  EXPECT_DOUBLE_EQ(s.sah_cost, 62.0 / 33.0);
  EXPECT_DOUBLE_EQ(s.binary_sah_cost, 62.0 / 33.0);
  EXPECT_EQ(s.internal_nodes, 2u);
  EXPECT_EQ(s.max_leaf_depth, 2u);
  EXPECT_DOUBLE_EQ(s.avg_leaf_depth, 5.0 / 3.0);  // leaf(4) at 1, leaves 2 and 3 at 2
  EXPECT_EQ(s.node_bytes, 128u);
}

TEST(Stats, RandomMeshSanity) {
  const auto triangles = test::random_triangles(20000, 4);
  BuildConfig config;
  const cpu::BuildOutput k2 = [&] { config.arity = 2; return cpu::build(triangles, config); }();
  const cpu::BuildOutput k8 = [&] { config.arity = 8; return cpu::build(triangles, config); }();
  const BvhStats s2 = compute_stats(k2.wide, k2.binary, k2.collapse, config.ct, config.ci);
  const BvhStats s8 = compute_stats(k8.wide, k8.binary, k8.collapse, config.ct, config.ci);
  // Same collapsed binary tree; a binary wide tree is that tree.
  EXPECT_NEAR(s2.sah_cost, s2.binary_sah_cost, 1e-9 * s2.sah_cost);
  EXPECT_DOUBLE_EQ(s2.binary_sah_cost, s8.binary_sah_cost);
  // Wider nodes skip internal nodes: fewer traversal steps, lower cost.
  EXPECT_LT(s8.sah_cost, s2.sah_cost);
  EXPECT_LT(s8.max_leaf_depth, s2.max_leaf_depth);
  EXPECT_EQ(s2.leaves, s8.leaves);  // the same BVH leaves
  EXPECT_NEAR(s2.binary_sah_cost,
              k2.collapse.cost[k2.binary.root] /
                  cpu::area_double(cpu::node_box(k2.binary.nodes[k2.binary.root])),
              1e-4 * s2.binary_sah_cost);
  std::uint64_t histogram_leaves = 0, histogram_triangles = 0;
  for (std::size_t size = 0; size < s8.leaf_size_histogram.size(); ++size) {
    histogram_leaves += s8.leaf_size_histogram[size];
    histogram_triangles += size * s8.leaf_size_histogram[size];
  }
  EXPECT_EQ(histogram_leaves, s8.leaves);
  EXPECT_EQ(histogram_triangles, triangles.size());
}

TEST(Stats, JsonFields) {
  const HandTree t;
  const WideBvh wide = cpu::widen(t.binary, t.collapsed, t.triangles, 4);
  const auto json = to_json(compute_stats(wide, t.binary, t.collapsed, 1, 1));
  EXPECT_EQ(json["leaves"], 3);
  EXPECT_EQ(json["leaf_size_histogram"].size(), 16u);
  EXPECT_EQ(json.begin().key(), "arity");
  EXPECT_TRUE(json.contains("sah_cost"));
  EXPECT_TRUE(json.contains("binary_sah_cost"));
}

}  // namespace
}  // namespace wbvh
