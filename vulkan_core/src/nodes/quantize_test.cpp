#include "nodes/quantize.h"

#include <gtest/gtest.h>

#include <bit>
#include <cmath>

#include "../../tests/procedural_meshes.h"
#include "bvh/cpu/reference.h"

namespace wbvh {
namespace {

// Every decoded child box contains the child's exact box and is at most two
// grid steps looser per side (one from the grid, one from float rounding);
// references and counts are as the wide node has them.
void expect_faithful(const WideBvh& bvh) {
  const std::vector<std::uint32_t> q = quantize_nodes(bvh);
  const std::uint32_t k = bvh.arity, words = gpu::quantized_node_words(k);
  ASSERT_EQ(q.size(), std::size_t{bvh.node_count} * words);
  for (std::uint32_t n = 0; n < bvh.node_count; ++n) {
    const std::uint32_t* node = &q[std::size_t{n} * words];
    const std::uint32_t info = node[gpu::kQuantizedInfoWord];
    ASSERT_EQ(info >> gpu::kQuantizedCountShift, bvh.child_count(n)) << "node " << n;
    for (std::uint32_t c = 0; c < k; ++c) {
      const std::uint32_t ref = node[gpu::quantized_ref_word(k) + c];
      ASSERT_EQ(ref, bvh.child_ref(n, c)) << "node " << n << " child " << c;
      if (c >= bvh.child_count(n)) continue;
      const gpu::Aabb exact = bvh.child_box(n, c), decoded = decode_quantized_box(q, k, n, c);
      const float* e = &exact.min_x;
      const float* d = &decoded.min_x;
      for (std::uint32_t i = 0; i < 6; ++i) {
        const std::uint32_t a = i % 3;
        const float step = std::bit_cast<float>(
            ((info >> (gpu::kQuantizedExponentShift * a)) & gpu::kQuantizedExponentMask) << gpu::kFloatExponentShift);
        const double looser = i < 3 ? double(e[i]) - d[i] : double(d[i]) - e[i];
        ASSERT_GE(looser, 0.0) << "node " << n << " child " << c << " plane " << i << " does not contain the child";
        ASSERT_LE(looser, 2.0 * step + std::abs(double(e[i])) * 1e-7) << "node " << n << " child " << c << " plane " << i;
      }
    }
  }
}

TEST(Quantize, ContainsEveryChildForEveryArity) {
  const auto meshes = {test::random_triangles(3000, 11), test::sliver_triangles(500, 3), test::flat_triangles(800, 5),
                       test::coincident_triangles(40), test::degenerate_triangles(300, 9)};
  for (const auto& mesh : meshes)
    for (std::uint32_t k : {2u, 4u, 6u, 8u}) {
      SCOPED_TRACE("arity " + std::to_string(k) + ", " + std::to_string(mesh.size()) + " triangles");
      expect_faithful(cpu::build(mesh, {.arity = k}).wide);
    }
}

// Coordinates far from the origin, where a grid step is many float ulps of
// the origin and the fma's rounding matters.
TEST(Quantize, ContainsChildrenFarFromTheOrigin) {
  auto mesh = test::random_triangles(2000, 17, 0.001f);
  for (gpu::Triangle& t : mesh)
    for (float* v = &t.v0x; v < &t.v0x + 9; ++v) *v = *v * 3.0f + 1.0e5f;
  expect_faithful(cpu::build(mesh, {.arity = 8}).wide);
}

TEST(Quantize, Deterministic) {
  const WideBvh bvh = cpu::build(test::random_triangles(1000, 2), {.arity = 4}).wide;
  EXPECT_EQ(quantize_nodes(bvh), quantize_nodes(bvh));
}

}  // namespace
}  // namespace wbvh
