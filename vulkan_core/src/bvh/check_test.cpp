#include "bvh/check.h"

#include <gtest/gtest.h>

#include <bit>
#include <utility>

#include "../../tests/procedural_meshes.h"
#include "bvh/cpu/reference.h"

namespace wbvh {
namespace {

// gtest without gmock: a substring assertion that prints the whole message.
::testing::AssertionResult HasSubstr(const std::string& message, const std::string& part) {
  if (message.find(part) != std::string::npos) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << "\"" << message << "\" lacks \"" << part << "\"";
}

class CheckWide : public ::testing::Test {
 protected:
  void SetUp() override {
    triangles_ = test::random_triangles(3000, 21);
    BuildConfig config;
    config.arity = 4;
    config.max_leaf_size = 8;
    wide_ = cpu::build(triangles_, config).wide;
    ASSERT_EQ(check_wide_bvh(wide_, triangles_, 8), std::nullopt);
  }

  std::size_t slot(std::uint32_t node, std::uint32_t c) const {
    return node * gpu::wide_node_words(wide_.arity) + gpu::kWideHeaderWords +
           c * gpu::kWideChildWords;
  }
  std::uint32_t& ref(std::uint32_t node, std::uint32_t c) {
    return wide_.nodes[slot(node, c) + gpu::kChildRefWord];
  }
  std::uint32_t count(std::uint32_t node) const {
    return wide_.nodes[node * gpu::wide_node_words(wide_.arity) + gpu::kWideCountWord];
  }
  bool is_leaf(std::uint32_t node, std::uint32_t c) { return ref(node, c) & gpu::kLeafFlag; }

  // The first (node, child) slot, from the end, that `want` accepts.
  template <typename Pred>
  std::pair<std::uint32_t, std::uint32_t> find_slot(Pred want) {
    for (std::uint32_t node = wide_.node_count; node-- > 0;) {
      for (std::uint32_t c = 0; c < count(node); ++c) {
        if (want(node, c)) return {node, c};
      }
    }
    ADD_FAILURE() << "no such slot";
    return {0, 0};
  }

  std::string violation(std::uint32_t max_leaf_size = 8) {
    const auto message = check_wide_bvh(wide_, triangles_, max_leaf_size);
    EXPECT_TRUE(message.has_value());
    return message.value_or("");
  }

  std::vector<gpu::Triangle> triangles_;
  WideBvh wide_;
};

TEST_F(CheckWide, SwappedTriangle) {
  const auto [node, c] = find_slot([&](auto n, auto c) { return is_leaf(n, c); });
  const std::uint32_t first = ref(node, c) & gpu::kLeafFirstMask;
  std::swap(wide_.triangles[first], wide_.triangles[first == 0 ? 1 : first - 1]);
  EXPECT_TRUE(HasSubstr(violation(), "differs from the original"));
  EXPECT_TRUE(HasSubstr(violation(), "node "));
}

TEST_F(CheckWide, ShrunkLeafBox) {
  const auto [node, c] = find_slot([&](auto n, auto c) { return is_leaf(n, c); });
  float& max_x = reinterpret_cast<float&>(wide_.nodes[slot(node, c) + gpu::kChildMaxWord]);
  max_x = std::bit_cast<float>(wide_.nodes[slot(node, c) + gpu::kChildMinWord]);  // max_x = min_x
  const std::string expected = "node " + std::to_string(node) + " child " + std::to_string(c) +
                               ": box does not contain triangle ";
  EXPECT_TRUE(HasSubstr(violation(), expected));
}

TEST_F(CheckWide, ShrunkInternalBox) {
  const auto [node, c] = find_slot([&](auto n, auto c) { return !is_leaf(n, c); });
  float& min_y = reinterpret_cast<float&>(wide_.nodes[slot(node, c) + gpu::kChildMinWord + 1]);
  min_y = std::bit_cast<float>(wide_.nodes[slot(node, c) + gpu::kChildMaxWord + 1]);  // min_y = max_y
  const std::string expected =
      "node " + std::to_string(node) + " child " + std::to_string(c) +
      ": box does not contain node ";
  EXPECT_TRUE(HasSubstr(violation(), expected));
}

TEST_F(CheckWide, DuplicatedRef) {
  // Point a later internal slot at the node an earlier one already references.
  const auto [node, c] = find_slot([&](auto n, auto c) { return !is_leaf(n, c) && n > 0; });
  const std::uint32_t original = ref(node, c);
  ref(node, c) = original - 1;  // a node with a smaller index is referenced earlier
  EXPECT_TRUE(HasSubstr(violation(), "is also referenced by node"));
}

TEST_F(CheckWide, NonContiguousChildren) {
  const auto [node, c] = find_slot([&](auto n, auto c) {
    return c > 0 && !is_leaf(n, c) && !is_leaf(n, c - 1);
  });
  std::swap(ref(node, c), ref(node, c - 1));
  // Reported at slot c - 1 or c, depending on what precedes them.
  EXPECT_TRUE(HasSubstr(violation(), "node " + std::to_string(node) + " child "));
  EXPECT_TRUE(HasSubstr(violation(), "does not follow internal child"));
}

TEST_F(CheckWide, ExceededArity) {
  const auto [node, c] = find_slot([&](auto n, auto c) { return c == 0 && count(n) == 4; });
  (void)c;
  wide_.nodes[node * gpu::wide_node_words(4) + gpu::kWideCountWord] = 5;
  EXPECT_TRUE(
      HasSubstr(violation(), "node " + std::to_string(node) + ": child count 5 is not in 1..4"));
}

TEST_F(CheckWide, LeafTooLargeAndUnusedSlotSet) {
  EXPECT_TRUE(HasSubstr(violation(1), "not 1..1"));
  const auto [node, c] = find_slot([&](auto n, auto c) { return c == 0 && count(n) < 4; });
  (void)c;
  wide_.nodes[slot(node, 3)] = 1;
  EXPECT_TRUE(HasSubstr(violation(), "node " + std::to_string(node) + ": unused child slot"));
}

TEST_F(CheckWide, UnreferencedNodeAndMissingTriangle) {
  wide_.nodes.resize(wide_.nodes.size() + gpu::wide_node_words(4), 0);
  ++wide_.node_count;
  EXPECT_TRUE(HasSubstr(violation(),
                        "node " + std::to_string(wide_.node_count - 1) + " is not referenced"));
  --wide_.node_count;
  wide_.nodes.resize(wide_.node_count * gpu::wide_node_words(4));

  const auto [node, c] = find_slot([&](auto n, auto c) {
    return is_leaf(n, c) && ((ref(n, c) >> gpu::kLeafCountShift) & gpu::kLeafCountMask) > 1;
  });
  ref(node, c) -= 1u << gpu::kLeafCountShift;
  EXPECT_TRUE(HasSubstr(violation(), "is in no leaf"));
}

TEST(CheckBinary, Corruptions) {
  const auto triangles = test::random_triangles(500, 3);
  const BinaryBvh valid =
      cpu::build_ploc(triangles, cpu::sort_by_code(cpu::compute_morton(triangles).codes), 16);
  ASSERT_EQ(check_binary_bvh(valid, triangles), std::nullopt);

  BinaryBvh shrunk = valid;
  shrunk.nodes[700].max_z = shrunk.nodes[700].min_z;
  EXPECT_TRUE(HasSubstr(check_binary_bvh(shrunk, triangles).value_or(""), "box does not contain"));

  BinaryBvh duplicated = valid;
  duplicated.nodes[900].left = duplicated.nodes[900].right;
  EXPECT_TRUE(HasSubstr(check_binary_bvh(duplicated, triangles).value_or(""),
                        "node 900 child " + std::to_string(valid.nodes[900].right) +
                            ": node is referenced twice"));

  BinaryBvh same_triangle = valid;
  same_triangle.nodes[1].left = same_triangle.nodes[0].left;
  EXPECT_EQ(check_binary_bvh(same_triangle, triangles).value_or(""),
            "leaf 1: triangle " + std::to_string(valid.nodes[0].left) + " is already in leaf 0");
}

}  // namespace
}  // namespace wbvh
