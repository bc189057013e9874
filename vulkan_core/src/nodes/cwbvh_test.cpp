#include "nodes/cwbvh.h"

#include <gtest/gtest.h>

#include <bit>
#include <cmath>

#include "../../tests/procedural_meshes.h"
#include "bvh/cpu/reference.h"
#include "common/error.h"

namespace wbvh {
namespace {

gpu::Aabb bounds_of(const gpu::Triangle& t) {
  return {std::min({t.v0x, t.v1x, t.v2x}), std::min({t.v0y, t.v1y, t.v2y}), std::min({t.v0z, t.v1z, t.v2z}),
          std::max({t.v0x, t.v1x, t.v2x}), std::max({t.v0y, t.v1y, t.v2y}), std::max({t.v0z, t.v1z, t.v2z})};
}

void expect_contains(const gpu::Aabb& outer, const gpu::Aabb& inner, const std::string& what) {
  const float* o = &outer.min_x;
  const float* i = &inner.min_x;
  for (int p = 0; p < 3; ++p) EXPECT_LE(o[p], i[p]) << what << " plane " << p;
  for (int p = 3; p < 6; ++p) EXPECT_GE(o[p], i[p]) << what << " plane " << p;
}

// Walks the CWBVH from the root as the traversal decodes it: counts how
// often each triangle is reached and checks every decoded slot box against
// the exact bounds of the triangles below it; returns those bounds.
gpu::Aabb walk(const Cwbvh& t, std::uint32_t node, std::vector<std::uint32_t>& reached) {
  const std::uint32_t* w = &t.nodes[std::size_t{node} * gpu::kCwbvhNodeWords];
  const std::uint32_t imask = w[gpu::kCwbvhInfoWord] >> gpu::kCwbvhImaskShift;
  gpu::Aabb all{INFINITY, INFINITY, INFINITY, -INFINITY, -INFINITY, -INFINITY};
  auto grow = [&](const gpu::Aabb& b) {
    all = {std::min(all.min_x, b.min_x), std::min(all.min_y, b.min_y), std::min(all.min_z, b.min_z),
           std::max(all.max_x, b.max_x), std::max(all.max_y, b.max_y), std::max(all.max_z, b.max_z)};
  };
  for (std::uint32_t s = 0; s < gpu::kCwbvhArity; ++s) {
    const std::uint32_t meta = cwbvh_meta(t.nodes, node, s);
    const std::string what = "node " + std::to_string(node) + " slot " + std::to_string(s);
    EXPECT_EQ(((imask >> s) & 1u) != 0, meta == gpu::kCwbvhMetaInternal + s) << what;
    if (meta == 0) continue;
    gpu::Aabb exact;
    if ((imask >> s) & 1u) {
      const std::uint32_t child = w[gpu::kCwbvhChildBaseWord] + std::popcount(imask & ((1u << s) - 1u));
      EXPECT_GT(child, node) << what;  // children after parents: the walk terminates
      if (child <= node || child >= t.node_count()) continue;
      exact = walk(t, child, reached);
    } else {
      const std::uint32_t count = std::popcount(meta >> gpu::kCwbvhMetaCountShift);
      const std::uint32_t offset = meta & gpu::kCwbvhMetaIndexMask;
      EXPECT_EQ(meta >> gpu::kCwbvhMetaCountShift, (1u << count) - 1u) << what << ": count not unary";
      EXPECT_LT(offset + count - 1, gpu::kCwbvhNodeHitShift) << what;
      exact = bounds_of(t.triangles.at(w[gpu::kCwbvhTriangleBaseWord] + offset));
      for (std::uint32_t i = 0; i < count; ++i) {
        const std::uint32_t tri = w[gpu::kCwbvhTriangleBaseWord] + offset + i;
        ++reached.at(tri);
        const gpu::Aabb b = bounds_of(t.triangles[tri]);
        exact = {std::min(exact.min_x, b.min_x), std::min(exact.min_y, b.min_y), std::min(exact.min_z, b.min_z),
                 std::max(exact.max_x, b.max_x), std::max(exact.max_y, b.max_y), std::max(exact.max_z, b.max_z)};
      }
    }
    expect_contains(decode_cwbvh_box(t.nodes, node, s), exact, what);
    grow(exact);
  }
  return all;
}

void expect_faithful(const WideBvh& wide, const std::vector<gpu::Triangle>& mesh) {
  const Cwbvh t = encode_cwbvh(wide);
  ASSERT_EQ(t.triangles.size(), mesh.size());
  ASSERT_EQ(t.nodes.size() % gpu::kCwbvhNodeWords, 0u);
  std::vector<std::uint32_t> reached(t.triangles.size(), 0), by_id(mesh.size(), 0);
  walk(t, 0, reached);
  for (std::size_t i = 0; i < reached.size(); ++i) {
    ASSERT_EQ(reached[i], 1u) << "triangle " << i << " reached " << reached[i] << " times";
    ++by_id.at(t.triangle_ids[i]);
    const gpu::Triangle& a = t.triangles[i];
    const gpu::Triangle& b = mesh[t.triangle_ids[i]];
    ASSERT_EQ(std::memcmp(&a, &b, sizeof a), 0) << "triangle " << i << " is not its id's";
  }
  for (std::size_t id = 0; id < by_id.size(); ++id) ASSERT_EQ(by_id[id], 1u) << "id " << id;
}

TEST(Cwbvh, EveryTriangleOnceAndDecodedBoxesContainTheExactOnes) {
  const auto meshes = {test::random_triangles(3000, 11), test::sliver_triangles(500, 3), test::flat_triangles(800, 5),
                       test::coincident_triangles(40), test::degenerate_triangles(300, 9)};
  for (const auto& mesh : meshes)
    for (std::uint32_t leaf : {1u, 4u, 15u}) {
      SCOPED_TRACE(std::to_string(mesh.size()) + " triangles, max leaf " + std::to_string(leaf));
      expect_faithful(cpu::build(mesh, {.arity = 8, .max_leaf_size = leaf}).wide, mesh);
    }
}

TEST(Cwbvh, ContainsChildrenFarFromTheOrigin) {
  auto mesh = test::random_triangles(2000, 17, 0.001f);
  for (gpu::Triangle& t : mesh)
    for (float* v = &t.v0x; v < &t.v0x + 9; ++v) *v = *v * 3.0f + 1.0e5f;
  expect_faithful(cpu::build(mesh, {.arity = 8}).wide, mesh);
}

TEST(Cwbvh, Deterministic) {
  const WideBvh bvh = cpu::build(test::random_triangles(1000, 2), {.arity = 8}).wide;
  EXPECT_EQ(encode_cwbvh(bvh).nodes, encode_cwbvh(bvh).nodes);
  EXPECT_EQ(encode_cwbvh(bvh).triangle_ids, encode_cwbvh(bvh).triangle_ids);
}

TEST(Cwbvh, RefusesOtherArities) {
  const WideBvh bvh = cpu::build(test::random_triangles(100, 2), {.arity = 4}).wide;
  EXPECT_THROW(encode_cwbvh(bvh), Error);
}

// A one-node wide tree by hand: leaf children of `sizes` triangles, child c
// a small cube of triangles around `centres[c]`.
struct HandBuilt {
  WideBvh wide;
  std::vector<gpu::Triangle> mesh;
};
HandBuilt hand_built(const std::vector<std::array<float, 3>>& centres, const std::vector<std::uint32_t>& sizes) {
  HandBuilt h;
  h.wide.arity = 8;
  h.wide.node_count = 1;
  h.wide.nodes.assign(gpu::wide_node_words(8), 0u);
  h.wide.nodes[gpu::kWideCountWord] = static_cast<std::uint32_t>(centres.size());
  for (std::size_t c = 0; c < centres.size(); ++c) {
    const auto [x, y, z] = centres[c];
    const std::uint32_t first = static_cast<std::uint32_t>(h.mesh.size());
    for (std::uint32_t i = 0; i < sizes[c]; ++i) {
      const float d = 0.01f * static_cast<float>(i);
      h.mesh.push_back({x - 0.1f, y - 0.1f + d, z - 0.1f, x + 0.1f, y - 0.1f + d, z + 0.1f, x, y + 0.1f, z});
    }
    const gpu::Aabb box{x - 0.1f, y - 0.1f, z - 0.1f, x + 0.1f, y + 0.1f + 0.01f * sizes[c], z + 0.1f};
    std::uint32_t* slot = &h.wide.nodes[gpu::kWideHeaderWords + c * gpu::kWideChildWords];
    std::memcpy(slot + gpu::kChildMinWord, &box.min_x, 12);
    std::memcpy(slot + gpu::kChildMaxWord, &box.max_x, 12);
    slot[gpu::kChildRefWord] = gpu::make_leaf_ref(first, sizes[c]);
  }
  h.wide.triangles = h.mesh;
  for (std::uint32_t i = 0; i < h.mesh.size(); ++i) h.wide.triangle_ids.push_back(i);
  return h;
}

// Slot s serves rays with the signs of s (bit a: axis a negative), so it
// holds the child met first along that diagonal: the cube corner opposite it.
TEST(Cwbvh, SlotsFollowTheOctantRule) {
  std::vector<std::array<float, 3>> corners;
  const std::uint32_t order[8] = {5, 2, 7, 0, 3, 6, 1, 4};  // children listed out of slot order
  for (std::uint32_t k : order)
    corners.push_back({(k & 1u) ? 1.0f : -1.0f, (k & 2u) ? 1.0f : -1.0f, (k & 4u) ? 1.0f : -1.0f});
  const HandBuilt h = hand_built(corners, std::vector<std::uint32_t>(8, 1));
  const Cwbvh t = encode_cwbvh(h.wide);
  ASSERT_EQ(t.node_count(), 1u);
  for (std::uint32_t s = 0; s < 8; ++s) {
    const gpu::Aabb b = decode_cwbvh_box(t.nodes, 0, s);
    for (std::uint32_t a = 0; a < 3; ++a) {
      const double centre = 0.5 * ((&b.min_x)[a] + (&b.max_x)[a]);
      EXPECT_EQ(centre > 0, ((s >> a) & 1u) != 0) << "slot " << s << " axis " << a;
    }
  }
  // Two children along x: the one at -x is met first by +x rays (slot 0).
  const HandBuilt pair = hand_built({{1, 0, 0}, {-1, 0, 0}}, {1, 1});
  const Cwbvh p = encode_cwbvh(pair.wide);
  EXPECT_LT(decode_cwbvh_box(p.nodes, 0, 0).max_x, 0.0f);
  EXPECT_GT(decode_cwbvh_box(p.nodes, 0, 1).min_x, 0.0f);
  for (std::uint32_t s = 2; s < 8; ++s) EXPECT_EQ(cwbvh_meta(p.nodes, 0, s), 0u) << "slot " << s;
}

// Leaves larger than kCwbvhMaxLeafTriangles: split into slots where they
// fit, else the largest becomes a node of its own.
TEST(Cwbvh, SplitsLargeLeaves) {
  const std::vector<std::array<float, 3>> four{{-1, -1, -1}, {1, -1, -1}, {-1, 1, 1}, {1, 1, 1}};
  const HandBuilt slots = hand_built(four, {6, 6, 6, 6});
  const Cwbvh in_slots = encode_cwbvh(slots.wide);
  EXPECT_EQ(in_slots.node_count(), 1u);
  EXPECT_EQ(in_slots.leaves_split_into_slots, 4u);
  EXPECT_EQ(in_slots.leaves_split_into_nodes, 0u);
  EXPECT_EQ(in_slots.leaf_slot_histogram[3], 8u);
  expect_faithful(slots.wide, slots.mesh);

  std::vector<std::array<float, 3>> eight;
  for (std::uint32_t k = 0; k < 8; ++k) eight.push_back({float(k), 0, 0});
  const HandBuilt nodes = hand_built(eight, {15, 1, 1, 1, 1, 1, 1, 2});
  const Cwbvh in_nodes = encode_cwbvh(nodes.wide);
  EXPECT_EQ(in_nodes.node_count(), 2u);
  EXPECT_EQ(in_nodes.leaves_split_into_nodes, 1u);
  EXPECT_EQ(in_nodes.leaf_slot_histogram[3], 5u);
  expect_faithful(nodes.wide, nodes.mesh);
}

}  // namespace
}  // namespace wbvh
