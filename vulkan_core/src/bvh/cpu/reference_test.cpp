#include "bvh/cpu/reference.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <bit>
#include <functional>
#include <numeric>
#include <string>

#include "../../../tests/procedural_meshes.h"
#include "bvh/check.h"
#include "bvh/cpu/aabb.h"
#include "bvh/cpu/binned_sah.h"
#include "common/error.h"

namespace wbvh::cpu {
namespace {

using test::box_triangle;
using test::make_triangle;

gpu::Triangle point(float x, float y, float z) { return make_triangle(x, y, z, x, y, z, x, y, z); }

struct NamedMesh {
  std::string name;
  std::vector<gpu::Triangle> triangles;
};

std::vector<NamedMesh> test_meshes() {
  std::vector<NamedMesh> meshes;
  for (std::size_t n : {1, 2, 3, 17, 10000, 100000}) {
    meshes.push_back({"random" + std::to_string(n), test::random_triangles(n, n)});
  }
  meshes.push_back({"coincident", test::coincident_triangles(300)});
  meshes.push_back({"degenerate", test::degenerate_triangles(1000, 7)});
  meshes.push_back({"flat", test::flat_triangles(1000, 8)});
  meshes.push_back({"slivers", test::sliver_triangles(1000, 9)});
  return meshes;
}

// Wide nodes in breadth-first order: the internal refs of nodes 0, 1, ... in
// slot order are exactly 1, 2, ...; leaf ranges in the same order tile the
// triangle buffer.
void expect_breadth_first_layout(const WideBvh& wide) {
  std::uint32_t next_node = 1;
  std::uint32_t next_triangle = 0;
  for (std::uint32_t node = 0; node < wide.node_count; ++node) {
    for (std::uint32_t c = 0; c < wide.child_count(node); ++c) {
      const std::uint32_t ref = wide.child_ref(node, c);
      if (ref & gpu::kLeafFlag) {
        ASSERT_EQ(ref & gpu::kLeafFirstMask, next_triangle) << "node " << node << " child " << c;
        next_triangle += (ref >> gpu::kLeafCountShift) & gpu::kLeafCountMask;
      } else {
        ASSERT_EQ(ref, next_node++) << "node " << node << " child " << c;
      }
    }
  }
  EXPECT_EQ(next_node, wide.node_count);
  EXPECT_EQ(next_triangle, wide.triangles.size());
}

TEST(CpuMorton, KnownCodes) {
  // Points: centroid == the point. Bounds [0,1]^3, so q = floor(1024 * p).
  const std::vector<gpu::Triangle> triangles{point(0, 0, 0), point(1, 1, 1),
                                             point(0.5f, 0.25f, 0.75f),
                                             make_triangle(0, 0, 0, 0.5f, 0.5f, 0.5f, 0, 0, 0)};
  const MortonResult m = compute_morton(triangles);
  EXPECT_EQ(m.centroid_bounds.min_x, 0.0f);
  EXPECT_EQ(m.centroid_bounds.max_z, 1.0f);
  ASSERT_EQ(m.codes.size(), 4u);
  EXPECT_EQ(m.codes[0], 0u);
  EXPECT_EQ(m.codes[1], (1u << 30) - 1);  // q = 1024 clamps to 1023 on every axis
  // qx = 512 (bit 9 -> 29), qy = 256 (bit 8 -> 25), qz = 768 (bits 8, 9 -> 24, 27).
  EXPECT_EQ(m.codes[2], (1u << 29) | (1u << 27) | (1u << 25) | (1u << 24));
  // Centroid (0.25, 0.25, 0.25): q = 256 on every axis -> bits 24, 25, 26.
  EXPECT_EQ(m.codes[3], 7u << 24);
}

TEST(CpuMorton, CellsAreCubes) {
  // Bounds [0,4] x [0,1] x [0,2]: one scale, 1024 / 4, on every axis.
  const std::vector<gpu::Triangle> triangles{point(0, 0, 0), point(4, 1, 2), point(1, 0.5f, 1)};
  const MortonResult m = compute_morton(triangles);
  // q = (1023 clamped, 256, 512) and (256, 128, 256).
  EXPECT_EQ(m.codes[1], 0x24924924u | (1u << 25) | (1u << 27));  // x: every x bit
  EXPECT_EQ(m.codes[2], (1u << 26) | (1u << 22) | (1u << 24));
}

TEST(CpuMorton, AxisWithoutExtentQuantizesToZero) {
  const MortonResult m = compute_morton(test::flat_triangles(100, 3));
  for (std::uint32_t code : m.codes) EXPECT_EQ(code & 0x09249249u, 0u) << code;  // z bits
  EXPECT_EQ(compute_morton(test::coincident_triangles(5)).codes, std::vector<std::uint32_t>(5, 0));
}

TEST(CpuSort, StableAscending) {
  test::SplitMix64 rng(42);
  std::vector<std::uint32_t> codes(5000);
  // Few distinct values spread over all four bytes: many ties in every digit.
  for (std::uint32_t& c : codes) c = static_cast<std::uint32_t>(rng.next() % 7) * 0x25A3C1F1u;
  codes[17] = 0xFFFFFFFFu;
  std::vector<std::uint32_t> expected(codes.size());
  std::iota(expected.begin(), expected.end(), 0u);
  std::stable_sort(expected.begin(), expected.end(),
                   [&](std::uint32_t a, std::uint32_t b) { return codes[a] < codes[b]; });
  EXPECT_EQ(sort_by_code(codes).order, expected);
  EXPECT_TRUE(sort_by_code(std::vector<std::uint32_t>{}).order.empty());
}

TEST(CpuLbvh, HandBuiltCodes) {
  // Sorted codes 0b000, 0b001, 0b100, 0b101: the root splits {0,1} | {2,3}.
  const std::vector<gpu::Triangle> triangles{box_triangle(4, 5), box_triangle(0, 1),
                                             box_triangle(5, 6), box_triangle(1, 2)};
  MortonResult morton;
  morton.codes = {4, 0, 5, 1};
  const SortResult sort = sort_by_code(morton.codes);
  ASSERT_EQ(sort.order, (std::vector<std::uint32_t>{1, 3, 0, 2}));
  const BinaryBvh bvh = build_lbvh(triangles, morton, sort);
  EXPECT_EQ(bvh.root, 4u);
  EXPECT_EQ(bvh.nodes[4].left, 5u);   // internal N + gamma, gamma = 1
  EXPECT_EQ(bvh.nodes[4].right, 6u);  // internal N + gamma + 1
  EXPECT_EQ(bvh.nodes[5].left, 0u);
  EXPECT_EQ(bvh.nodes[5].right, 1u);
  EXPECT_EQ(bvh.nodes[6].left, 2u);
  EXPECT_EQ(bvh.nodes[6].right, 3u);
  EXPECT_EQ(bvh.nodes[0].left, 1u);  // leaf s holds triangle order[s]
  EXPECT_EQ(bvh.nodes[4].max_x, 6.0f);
  EXPECT_EQ(check_binary_bvh(bvh, triangles), std::nullopt);
}

TEST(CpuPloc, HandBuiltMerges) {
  // Sorted by x: boxes [0,1] [1,2] [10,11] [15,16]. Pair areas (2*dx + 1):
  // (0,1) 5, (1,2) 21, (2,3) 13: the two outer pairs are mutual.
  const std::vector<gpu::Triangle> triangles{box_triangle(10, 11), box_triangle(0, 1),
                                             box_triangle(15, 16), box_triangle(1, 2)};
  const SortResult sort = sort_by_code(compute_morton(triangles).codes);
  ASSERT_EQ(sort.order, (std::vector<std::uint32_t>{1, 3, 0, 2}));
  const BinaryBvh bvh = build_ploc(triangles, sort, 16);
  EXPECT_EQ(bvh.ploc_iterations, 2u);
  EXPECT_EQ(bvh.root, 6u);
  EXPECT_EQ(bvh.nodes[4].left, 0u);  // creators numbered in position order
  EXPECT_EQ(bvh.nodes[4].right, 1u);
  EXPECT_EQ(bvh.nodes[5].left, 2u);
  EXPECT_EQ(bvh.nodes[5].right, 3u);
  EXPECT_EQ(bvh.nodes[6].left, 4u);
  EXPECT_EQ(bvh.nodes[6].right, 5u);
  EXPECT_EQ(area(node_box(bvh.nodes[6])), 33.0f);
}

TEST(CpuPloc, UnmergedClusterKeepsItsPosition) {
  // [0,1] [1,2] [10,11]: position 2's nearest is 1, which is not mutual.
  const std::vector<gpu::Triangle> triangles{box_triangle(0, 1), box_triangle(1, 2),
                                             box_triangle(10, 11)};
  const BinaryBvh bvh = build_ploc(triangles, sort_by_code(compute_morton(triangles).codes), 1);
  EXPECT_EQ(bvh.ploc_iterations, 2u);
  EXPECT_EQ(bvh.nodes[3].left, 0u);
  EXPECT_EQ(bvh.nodes[3].right, 1u);
  EXPECT_EQ(bvh.nodes[4].left, 3u);  // C = [3, 2]
  EXPECT_EQ(bvh.nodes[4].right, 2u);
}

TEST(CpuPloc, RunsOfIdenticalBoxesPairUpAndHalveEachIteration) {
  // All areas tie: adjacent pairs with an even lower position win, so
  // 40 clusters become 20, 10, 5, 3, 2, 1.
  const auto triangles = test::coincident_triangles(40);
  const BinaryBvh bvh = build_ploc(triangles, sort_by_code(compute_morton(triangles).codes), 16);
  EXPECT_EQ(bvh.ploc_iterations, 6u);
  EXPECT_EQ(bvh.root, 78u);
  EXPECT_EQ(bvh.nodes[40].left, 0u);
  EXPECT_EQ(bvh.nodes[40].right, 1u);
  EXPECT_EQ(bvh.nodes[41].left, 2u);
  EXPECT_EQ(bvh.nodes[41].right, 3u);
  EXPECT_EQ(bvh.nodes[60].left, 40u);
  EXPECT_EQ(bvh.nodes[60].right, 41u);
  EXPECT_EQ(check_binary_bvh(bvh, triangles), std::nullopt);
}

TEST(CpuBinaryBuilders, ValidTrees) {
  for (const NamedMesh& mesh : test_meshes()) {
    SCOPED_TRACE(mesh.name);
    const MortonResult morton = compute_morton(mesh.triangles);
    const SortResult sort = sort_by_code(morton.codes);
    const BinaryBvh ploc = build_ploc(mesh.triangles, sort, 16);
    EXPECT_EQ(check_binary_bvh(ploc, mesh.triangles), std::nullopt);
    const std::size_t n = mesh.triangles.size();
    EXPECT_EQ(ploc.root, n == 1 ? 0 : 2 * n - 2);
    EXPECT_EQ(ploc.ploc_iterations == 0, n == 1);
    EXPECT_EQ(check_binary_bvh(build_lbvh(mesh.triangles, morton, sort), mesh.triangles),
              std::nullopt);
    EXPECT_EQ(check_binary_bvh(build_binned_sah(mesh.triangles), mesh.triangles), std::nullopt);
  }
}

// Sum of the internal nodes' areas, the treelet restructuring's objective.
double internal_area(const BinaryBvh& bvh) {
  double sum = 0;
  for (std::size_t i = bvh.leaf_count; i < bvh.nodes.size(); ++i) sum += area_double(node_box(bvh.nodes[i]));
  return sum;
}

TEST(CpuTreelet, HandBuiltRestructure) {
  // A = [0,1], B = [10,11], C = [1,2] as ((A, B), C): areas (2*dx + 1) 23 + 23.
  // ((A, C), B) costs 5 + 23; the root keeps its index, node 3 becomes (A, C).
  const std::vector<gpu::Triangle> triangles{box_triangle(0, 1), box_triangle(10, 11), box_triangle(1, 2)};
  BinaryBvh bvh;
  bvh.leaf_count = 3;
  bvh.root = 4;
  for (std::uint32_t t = 0; t < 3; ++t)
    bvh.nodes.push_back(make_node(triangle_box(triangles[t]), t, gpu::kInvalidIndex));
  bvh.nodes.push_back(make_node(box_union(triangle_box(triangles[0]), triangle_box(triangles[1])), 0, 1));
  bvh.nodes.push_back(make_node(box_union(node_box(bvh.nodes[3]), triangle_box(triangles[2])), 3, 2));
  BinaryBvh unchanged = bvh;
  restructure_treelets(unchanged, 0, 1);
  EXPECT_EQ(unchanged.nodes[3].right, 1u);
  restructure_treelets(unchanged, 7, 4);  // the root has 3 triangles below it
  EXPECT_EQ(unchanged.nodes[3].right, 1u);
  BinaryBvh at_three = bvh;
  restructure_treelets(at_three, 7, 3);
  EXPECT_EQ(at_three.nodes[3].right, 2u);
  restructure_treelets(bvh, 7, 1);
  EXPECT_EQ(bvh.nodes[4].left, 3u);
  EXPECT_EQ(bvh.nodes[4].right, 1u);
  EXPECT_EQ(bvh.nodes[3].left, 0u);
  EXPECT_EQ(bvh.nodes[3].right, 2u);
  EXPECT_EQ(area(node_box(bvh.nodes[3])), 5.0f);
  EXPECT_EQ(area(node_box(bvh.nodes[4])), 23.0f);
  EXPECT_EQ(check_binary_bvh(bvh, triangles), std::nullopt);
}

TEST(CpuTreelet, ValidTreesOfNoMoreArea) {
  for (const NamedMesh& mesh : test_meshes()) {
    SCOPED_TRACE(mesh.name);
    const BinaryBvh ploc =
        build_ploc(mesh.triangles, sort_by_code(compute_morton(mesh.triangles).codes), 16);
    for (std::uint32_t leaves : {3u, 5u, 7u}) {
      BinaryBvh restructured = ploc;
      restructure_treelets(restructured, leaves, 1);
      EXPECT_EQ(check_binary_bvh(restructured, mesh.triangles), std::nullopt) << leaves;
      EXPECT_EQ(restructured.root, ploc.root);
      EXPECT_LE(internal_area(restructured), internal_area(ploc) * (1 + 1e-6)) << leaves;
    }
  }
  // On random triangles PLOC++'s tree is not optimal in every treelet.
  const auto triangles = test::random_triangles(10000, 3);
  const BinaryBvh ploc = build_ploc(triangles, sort_by_code(compute_morton(triangles).codes), 16);
  BinaryBvh restructured = ploc;
  restructure_treelets(restructured, 7, 1);
  EXPECT_LT(internal_area(restructured), internal_area(ploc) * 0.999);
}

bool same_topology(const BinaryBvh& a, const BinaryBvh& b) {
  for (std::size_t i = a.leaf_count; i < a.nodes.size(); ++i)
    if (a.nodes[i].left != b.nodes[i].left || a.nodes[i].right != b.nodes[i].right) return false;
  return true;
}

TEST(CpuTreelet, MinTrianglesSkipsTheSmallTreelets) {
  const auto triangles = test::random_triangles(10000, 3);
  const BinaryBvh ploc = build_ploc(triangles, sort_by_code(compute_morton(triangles).codes), 16);
  BinaryBvh none = ploc, all = ploc, large = ploc;
  restructure_treelets(none, 7, 10001);  // more than the tree holds: no treelet
  EXPECT_TRUE(same_topology(none, ploc));
  restructure_treelets(all, 7, 1);
  restructure_treelets(large, 7, 16);
  EXPECT_EQ(check_binary_bvh(large, triangles), std::nullopt);
  EXPECT_FALSE(same_topology(large, ploc));
  EXPECT_FALSE(same_topology(large, all));
  EXPECT_LT(internal_area(large), internal_area(ploc));
}

TEST(CpuCollapse, HandBuiltCosts) {
  // The tree of CpuPloc.HandBuiltMerges: leaves of area 3, node 4 = [0,2]
  // (area 5), node 5 = [10,16] (13), root 6 = [0,16] (33).
  const std::vector<gpu::Triangle> triangles{box_triangle(0, 1), box_triangle(1, 2),
                                             box_triangle(10, 11), box_triangle(15, 16)};
  const BinaryBvh bvh = build_ploc(triangles, sort_by_code(compute_morton(triangles).codes), 16);
  const CollapseResult c = collapse(bvh, 1.0f, 1.0f, 15);
  EXPECT_EQ(c.cost[0], 3.0f);
  EXPECT_EQ(c.collapsible[4], 1u);  // leaf 5 * 2 = 10 <= keep 5 + 6 = 11
  EXPECT_EQ(c.cost[4], 10.0f);
  EXPECT_EQ(c.collapsible[5], 0u);  // leaf 13 * 2 = 26 > keep 13 + 6 = 19
  EXPECT_EQ(c.cost[5], 19.0f);
  EXPECT_EQ(c.collapsible[6], 0u);  // keep 33 + 10 + 19 = 62
  EXPECT_EQ(c.cost[6], 62.0f);
  EXPECT_EQ(c.prim_count[6], 4u);

  const CollapseResult small = collapse(bvh, 1.0f, 1.0f, 1);  // no leaf above 1 triangle
  EXPECT_EQ(small.collapsible[4], 0u);
  EXPECT_EQ(small.cost[4], 11.0f);
}

TEST(CpuCollapse, EqualCostCollapses) {
  // Children [0,1] and [1.5,2.5] (area 3), parent [0,2.5] (area 6), ct = ci = 1:
  // leaf 6 * 2 = 12 == keep 6 + 3 + 3.
  const std::vector<gpu::Triangle> triangles{box_triangle(0, 1), box_triangle(1.5f, 2.5f)};
  const BinaryBvh bvh = build_ploc(triangles, sort_by_code(compute_morton(triangles).codes), 16);
  const CollapseResult c = collapse(bvh, 1.0f, 1.0f, 15);
  EXPECT_EQ(c.cost[bvh.root], 12.0f);
  EXPECT_EQ(c.collapsible[bvh.root], 1u);
  EXPECT_EQ(collapse(bvh, 1.0001f, 1.0f, 15).collapsible[bvh.root], 1u);
  EXPECT_EQ(collapse(bvh, 0.9999f, 1.0f, 15).collapsible[bvh.root], 0u);
}

TEST(CpuCollapse, RuleAndLeafSizeOnRandomMesh) {
  const auto triangles = test::random_triangles(10000, 5);
  const BinaryBvh bvh = build_ploc(triangles, sort_by_code(compute_morton(triangles).codes), 16);
  for (std::uint32_t max_leaf : {1u, 4u, 15u}) {
    const CollapseResult c = collapse(bvh, 2.0f, 1.0f, max_leaf);
    for (std::uint32_t n = bvh.leaf_count; n < bvh.nodes.size(); ++n) {
      const gpu::BinaryNode& b = bvh.nodes[n];
      const float a = area(node_box(b));
      const float keep = 2.0f * a + (c.cost[b.left] + c.cost[b.right]);
      const float leaf = a * float(c.prim_count[n]);
      ASSERT_EQ(c.prim_count[n], c.prim_count[b.left] + c.prim_count[b.right]);
      ASSERT_EQ(c.collapsible[n], c.prim_count[n] <= max_leaf && leaf <= keep);
      ASSERT_EQ(c.cost[n], c.collapsible[n] ? leaf : keep);
    }
  }
}

TEST(CpuWiden, HandBuiltLayout) {
  const std::vector<gpu::Triangle> triangles{box_triangle(0, 1), box_triangle(1, 2),
                                             box_triangle(10, 11), box_triangle(15, 16)};
  const BinaryBvh bvh = build_ploc(triangles, sort_by_code(compute_morton(triangles).codes), 16);
  auto ref = [](const WideBvh& w, std::uint32_t node, std::uint32_t c) { return w.child_ref(node, c); };

  // Nothing collapses: [4, 5] -> open 5 (area 13 > 5) -> [4, 2, 3] -> open 4
  // -> [0, 2, 3, 1].
  const CollapseResult none = collapse(bvh, 1e-3f, 1.0f, 1);
  const WideBvh wide4 = widen(bvh, none, triangles, 4);
  ASSERT_EQ(wide4.node_count, 1u);
  EXPECT_EQ(wide4.nodes[0], 4u);
  EXPECT_EQ(ref(wide4, 0, 0), gpu::make_leaf_ref(0, 1));
  EXPECT_EQ(ref(wide4, 0, 1), gpu::make_leaf_ref(1, 1));
  EXPECT_EQ(ref(wide4, 0, 2), gpu::make_leaf_ref(2, 1));
  EXPECT_EQ(ref(wide4, 0, 3), gpu::make_leaf_ref(3, 1));
  EXPECT_EQ(wide4.triangle_ids, (std::vector<std::uint32_t>{0, 2, 3, 1}));
  EXPECT_EQ(std::bit_cast<float>(wide4.nodes[2 + 7 + 3]), 11.0f);  // child 1 max_x

  // Binary (K=2): node 0 = [4, 5], node 1 = 4 -> [0, 1], node 2 = 5 -> [2, 3].
  const WideBvh wide2 = widen(bvh, none, triangles, 2);
  ASSERT_EQ(wide2.node_count, 3u);
  EXPECT_EQ(ref(wide2, 0, 0), 1u);
  EXPECT_EQ(ref(wide2, 0, 1), 2u);
  EXPECT_EQ(ref(wide2, 1, 1), gpu::make_leaf_ref(1, 1));
  EXPECT_EQ(ref(wide2, 2, 0), gpu::make_leaf_ref(2, 1));

  // ct = ci = 1: node 4 collapses into a leaf of 2 (its triangles left first).
  const CollapseResult collapsed = collapse(bvh, 1.0f, 1.0f, 15);
  const WideBvh leafy = widen(bvh, collapsed, triangles, 4);
  ASSERT_EQ(leafy.node_count, 1u);
  EXPECT_EQ(leafy.child_count(0), 3u);
  EXPECT_EQ(ref(leafy, 0, 0), gpu::make_leaf_ref(0, 2));
  EXPECT_EQ(ref(leafy, 0, 1), gpu::make_leaf_ref(2, 1));
  EXPECT_EQ(ref(leafy, 0, 2), gpu::make_leaf_ref(3, 1));
  EXPECT_EQ(leafy.triangle_ids, (std::vector<std::uint32_t>{0, 1, 2, 3}));
  for (std::size_t w = gpu::kWideHeaderWords + 3 * gpu::kWideChildWords; w < gpu::wide_node_words(4); ++w)
    EXPECT_EQ(leafy.nodes[w], 0u);  // the fourth slot is unused

  // Everything in one leaf: the root is not openable and is the only child.
  const WideBvh single = widen(bvh, collapse(bvh, 1e3f, 1.0f, 15), triangles, 8);
  ASSERT_EQ(single.node_count, 1u);
  EXPECT_EQ(single.nodes[0], 1u);
  EXPECT_EQ(ref(single, 0, 0), gpu::make_leaf_ref(0, 4));
}

TEST(CpuWiden, ValidForEveryArityAndCost) {
  const auto triangles = test::random_triangles(10000, 11);
  const BinaryBvh bvh = build_ploc(triangles, sort_by_code(compute_morton(triangles).codes), 16);
  for (int ct = 1; ct <= 6; ++ct) {
    const CollapseResult c = collapse(bvh, float(ct), 2.0f, 15);
    double previous_avg_children = 0;
    for (std::uint32_t arity : {2u, 4u, 6u, 8u}) {
      SCOPED_TRACE("ct " + std::to_string(ct) + " arity " + std::to_string(arity));
      const WideBvh wide = widen(bvh, c, triangles, arity);
      ASSERT_EQ(check_wide_bvh(wide, triangles, 15), std::nullopt);
      expect_breadth_first_layout(wide);
      std::uint64_t children = 0;
      for (std::uint32_t n = 0; n < wide.node_count; ++n) {
        children += wide.child_count(n);
      }
      // The greedy conversion does not make this monotone for every cost
      // (at ct = 3 this mesh has 3.78 children per node for K=6, 3.71 for
      // K=8); at the paper's ct = 2 it is.
      const double avg_children = double(children) / wide.node_count;
      if (ct == 2) {
        EXPECT_GT(avg_children, previous_avg_children);
      }
      previous_avg_children = avg_children;
    }
  }
}

TEST(CpuBuild, AllStagesOnSpecialMeshes) {
  for (const NamedMesh& mesh : test_meshes()) {
    for (Builder builder : {Builder::kPloc, Builder::kLbvh}) {
      SCOPED_TRACE(mesh.name + " " + to_string(builder));
      BuildConfig config;
      config.builder = builder;
      config.arity = 8;
      config.max_leaf_size = 4;
      const BuildOutput out = build(mesh.triangles, config);
      EXPECT_EQ(check_wide_bvh(out.wide, mesh.triangles, 4), std::nullopt);
    }
  }
}

TEST(CpuBuild, RejectsBadInput) {
  EXPECT_THROW(build({}, BuildConfig{}), Error);
  BuildConfig bad;
  bad.arity = 3;
  EXPECT_THROW(build(test::random_triangles(4, 1), bad), Error);
}

TEST(CpuBinnedSah, CostCloseToPloc) {
  const auto triangles = test::random_triangles(10000, 13);
  const BinaryBvh ploc = build_ploc(triangles, sort_by_code(compute_morton(triangles).codes), 16);
  const BinaryBvh sah = build_binned_sah(triangles);
  ASSERT_EQ(check_binary_bvh(sah, triangles), std::nullopt);
  auto normalized_cost = [](const BinaryBvh& bvh) {
    return collapse(bvh, 2.0f, 2.0f, 15).cost[bvh.root] / area(node_box(bvh.nodes[bvh.root]));
  };
  const float ploc_cost = normalized_cost(ploc);
  const float sah_cost = normalized_cost(sah);
  EXPECT_LT(ploc_cost, 1.25f * sah_cost) << "PLOC " << ploc_cost << " binned SAH " << sah_cost;
  EXPECT_GT(ploc_cost, 0.75f * sah_cost) << "PLOC " << ploc_cost << " binned SAH " << sah_cost;
}

}  // namespace
}  // namespace wbvh::cpu
