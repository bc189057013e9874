#include "bvh/check.h"

#include <cstring>
#include <vector>

#include "bvh/cpu/aabb.h"

namespace wbvh {
namespace {

using cpu::contains;
using cpu::node_box;
using cpu::triangle_box;

std::string str(std::uint64_t v) { return std::to_string(v); }

bool same_triangle(const gpu::Triangle& a, const gpu::Triangle& b) {
  return std::memcmp(&a, &b, sizeof(gpu::Triangle)) == 0;
}

}  // namespace

std::optional<std::string> check_binary_bvh(const BinaryBvh& bvh,
                                            std::span<const gpu::Triangle> triangles) {
  const std::size_t n = triangles.size();
  if (n == 0) return "mesh has no triangles";
  if (bvh.leaf_count != n) {
    return "leaf_count " + str(bvh.leaf_count) + " but the mesh has " + str(n) + " triangles";
  }
  const std::size_t node_count = 2 * n - 1;
  if (bvh.nodes.size() != node_count) {
    return str(bvh.nodes.size()) + " nodes, expected 2N-1 = " + str(node_count);
  }
  if (n == 1 ? bvh.root != 0 : (bvh.root < n || bvh.root >= node_count)) {
    return "root " + str(bvh.root) + " is not " + (n == 1 ? "leaf 0" : "an internal node");
  }

  std::vector<std::uint32_t> leaf_of(n, gpu::kInvalidIndex);
  for (std::uint32_t s = 0; s < n; ++s) {
    const gpu::BinaryNode& leaf = bvh.nodes[s];
    const std::string name = "leaf " + str(s);
    if (leaf.right != gpu::kInvalidIndex) {
      return name + ": right is " + str(leaf.right) + ", not invalid";
    }
    if (leaf.left >= n) return name + ": triangle " + str(leaf.left) + " out of range";
    if (leaf_of[leaf.left] != gpu::kInvalidIndex) {
      return name + ": triangle " + str(leaf.left) + " is already in leaf " +
             str(leaf_of[leaf.left]);
    }
    leaf_of[leaf.left] = s;
    if (!contains(node_box(leaf), triangle_box(triangles[leaf.left]))) {
      return name + ": box does not contain triangle " + str(leaf.left);
    }
  }

  std::vector<bool> referenced(node_count, false);
  referenced[bvh.root] = true;
  std::vector<std::uint32_t> stack{bvh.root};
  while (!stack.empty()) {
    const std::uint32_t node = stack.back();
    stack.pop_back();
    if (node < n) continue;
    const gpu::BinaryNode& b = bvh.nodes[node];
    for (const std::uint32_t child : {b.left, b.right}) {
      const std::string name = "node " + str(node) + " child " + str(child);
      if (child >= node_count) return name + ": out of range";
      if (child == bvh.root) return name + ": references the root";
      if (referenced[child]) return name + ": node is referenced twice";
      referenced[child] = true;
      if (!contains(node_box(b), node_box(bvh.nodes[child]))) {
        return name + ": box does not contain the child's box";
      }
      stack.push_back(child);
    }
  }
  for (std::size_t node = 0; node < node_count; ++node) {
    if (!referenced[node]) return "node " + str(node) + " is not reachable from the root";
  }
  return std::nullopt;
}

std::optional<std::string> check_wide_bvh(const WideBvh& bvh,
                                          std::span<const gpu::Triangle> original_triangles,
                                          std::uint32_t max_leaf_size) {
  const std::uint32_t k = bvh.arity;
  if (k != 2 && k != 4 && k != 6 && k != 8) return "arity " + str(k) + " is not 2, 4, 6 or 8";
  const std::size_t words = gpu::wide_node_words(k);
  if (bvh.node_count == 0) return "no nodes";
  if (bvh.nodes.size() != bvh.node_count * words) {
    return str(bvh.nodes.size()) + " node words, expected " + str(bvh.node_count) + " nodes * " +
           str(words);
  }
  const std::size_t n = original_triangles.size();
  if (bvh.triangles.size() != n || bvh.triangle_ids.size() != n) {
    return str(bvh.triangles.size()) + " reordered triangles and " + str(bvh.triangle_ids.size()) +
           " triangle ids for a mesh of " + str(n);
  }

  constexpr std::uint32_t kNone = gpu::kInvalidIndex;
  std::vector<std::uint32_t> parent(bvh.node_count, kNone);     // referencing node
  std::vector<std::uint32_t> parent_slot(bvh.node_count, kNone);
  std::vector<std::uint32_t> leaf_of(n, kNone);                 // reordered t -> node
  std::vector<std::uint32_t> reordered_of(n, kNone);            // original id -> reordered t
  std::vector<std::uint32_t> queue{0};
  for (std::size_t q = 0; q < queue.size(); ++q) {
    const std::uint32_t node = queue[q];
    const std::string name = "node " + str(node);
    const std::uint32_t count = bvh.child_count(node);
    if (count == 0 || count > k) {
      return name + ": child count " + str(count) + " is not in 1.." + str(k);
    }
    if (const std::uint32_t reserved = bvh.word(node, gpu::kWideReservedWord); reserved != 0)
      return name + ": reserved word is " + str(reserved) + ", not 0";
    for (std::size_t w = gpu::kWideHeaderWords + count * gpu::kWideChildWords; w < words; ++w) {
      if (bvh.word(node, w) != 0) return name + ": unused child slot word " + str(w) + " is not 0";
    }
    std::uint32_t previous_internal = kNone;
    for (std::uint32_t c = 0; c < count; ++c) {
      const std::string slot = name + " child " + str(c);
      const gpu::Aabb box = bvh.child_box(node, c);
      if (parent[node] != kNone && !contains(bvh.child_box(parent[node], parent_slot[node]), box)) {
        return "node " + str(parent[node]) + " child " + str(parent_slot[node]) +
               ": box does not contain " + slot + "'s box";
      }
      const std::uint32_t ref = bvh.child_ref(node, c);
      if (ref & gpu::kLeafFlag) {
        const std::uint32_t size = (ref >> gpu::kLeafCountShift) & gpu::kLeafCountMask;
        const std::uint32_t first = ref & gpu::kLeafFirstMask;
        if (size == 0 || size > max_leaf_size) {
          return slot + ": leaf of " + str(size) + " triangles, not 1.." + str(max_leaf_size);
        }
        if (std::size_t{first} + size > n) {
          return slot + ": leaf triangles [" + str(first) + ", " + str(first + size) +
                 ") exceed " + str(n);
        }
        for (std::uint32_t t = first; t < first + size; ++t) {
          const std::uint32_t id = bvh.triangle_ids[t];
          const std::string tri = "triangle " + str(id) + " (reordered " + str(t) + ")";
          if (leaf_of[t] != kNone) {
            return slot + ": reordered triangle " + str(t) + " is also in a leaf of node " +
                   str(leaf_of[t]);
          }
          leaf_of[t] = node;
          if (id >= n) return slot + ": " + tri + " is out of range";
          if (reordered_of[id] != kNone) {
            return slot + ": " + tri + " is also reordered triangle " + str(reordered_of[id]);
          }
          reordered_of[id] = t;
          if (!same_triangle(bvh.triangles[t], original_triangles[id])) {
            return slot + ": " + tri + " differs from the original";
          }
          if (!contains(box, triangle_box(bvh.triangles[t]))) {
            return slot + ": box does not contain " + tri;
          }
        }
        continue;
      }
      if (ref >= bvh.node_count) return slot + ": node " + str(ref) + " out of range";
      if (ref == 0) return slot + ": references the root";
      if (parent[ref] != kNone) {
        return slot + ": node " + str(ref) + " is also referenced by node " + str(parent[ref]) +
               " child " + str(parent_slot[ref]);
      }
      if (previous_internal != kNone && ref != previous_internal + 1) {
        return slot + ": internal child " + str(ref) + " does not follow internal child " +
               str(previous_internal);
      }
      previous_internal = ref;
      parent[ref] = node;
      parent_slot[ref] = c;
      queue.push_back(ref);
    }
  }
  for (std::uint32_t node = 1; node < bvh.node_count; ++node) {
    if (parent[node] == kNone) return "node " + str(node) + " is not referenced";
  }
  for (std::size_t t = 0; t < n; ++t) {
    if (leaf_of[t] == kNone) return "reordered triangle " + str(t) + " is in no leaf";
  }
  return std::nullopt;
}

}  // namespace wbvh
