#include <bit>
#include <utility>

#include "bvh/cpu/aabb.h"
#include "bvh/cpu/reference.h"

namespace wbvh::cpu {
namespace {

class WideConverter {
 public:
  WideConverter(const BinaryBvh& bvh, const CollapseResult& collapsed,
                std::span<const gpu::Triangle> triangles, std::uint32_t arity)
      : bvh_(bvh), collapsed_(collapsed), triangles_(triangles), arity_(arity) {}

  WideBvh run() {
    out_.arity = arity_;
    out_.triangles.reserve(triangles_.size());
    out_.triangle_ids.reserve(triangles_.size());
    add_node();
    // One level at a time: (binary node, wide node) of every node in it.
    std::vector<std::pair<std::uint32_t, std::uint32_t>> level{{bvh_.root, 0}};
    std::vector<std::pair<std::uint32_t, std::uint32_t>> next_level;
    while (!level.empty()) {
      next_level.clear();
      for (const auto& [binary, wide] : level) {
        const std::vector<std::uint32_t> children = wide_children(binary);
        // An offset, not a pointer: add_node() below may reallocate.
        const std::size_t base = std::size_t{wide} * gpu::wide_node_words(arity_);
        out_.nodes[base] = static_cast<std::uint32_t>(children.size());
        for (std::size_t c = 0; c < children.size(); ++c) {
          const std::uint32_t child = children[c];
          std::uint32_t ref;
          if (openable(child)) {
            ref = add_node();
            next_level.emplace_back(child, ref);
          } else {
            ref = gpu::make_leaf_ref(static_cast<std::uint32_t>(out_.triangles.size()),
                                     collapsed_.prim_count[child]);
            append_triangles(child);
          }
          write_child(base + gpu::kWideHeaderWords + c * gpu::kWideChildWords,
                      node_box(bvh_.nodes[child]), ref);
        }
      }
      level.swap(next_level);
    }
    return std::move(out_);
  }

 private:
  bool openable(std::uint32_t node) const {
    return node >= bvh_.leaf_count && collapsed_.collapsible[node] == 0;
  }

  // Opens the largest openable entry until there are `arity` (README 5).
  std::vector<std::uint32_t> wide_children(std::uint32_t binary) const {
    if (!openable(binary)) return {binary};
    std::vector<std::uint32_t> list{bvh_.nodes[binary].left, bvh_.nodes[binary].right};
    while (list.size() < arity_) {
      std::size_t largest = list.size();
      float largest_area = 0.0f;
      for (std::size_t p = 0; p < list.size(); ++p) {
        if (!openable(list[p])) continue;
        const float a = area(node_box(bvh_.nodes[list[p]]));
        if (largest == list.size() || a > largest_area) {
          largest = p;
          largest_area = a;
        }
      }
      if (largest == list.size()) break;
      const gpu::BinaryNode& opened = bvh_.nodes[list[largest]];
      list[largest] = opened.left;
      list.push_back(opened.right);
    }
    return list;
  }

  // New zero-filled wide node (unused child slots stay zero).
  std::uint32_t add_node() {
    out_.nodes.resize(out_.nodes.size() + gpu::wide_node_words(arity_), 0u);
    return out_.node_count++;
  }

  void write_child(std::size_t offset, const gpu::Aabb& box, std::uint32_t ref) {
    const float coords[6] = {box.min_x, box.min_y, box.min_z, box.max_x, box.max_y, box.max_z};
    for (int k = 0; k < 6; ++k) out_.nodes[offset + gpu::kChildMinWord + k] = std::bit_cast<std::uint32_t>(coords[k]);
    out_.nodes[offset + gpu::kChildRefWord] = ref;
  }

  // The binary leaves below `node`, left subtree before right subtree.
  void append_triangles(std::uint32_t node) {
    stack_.assign(1, node);
    while (!stack_.empty()) {
      const std::uint32_t n = stack_.back();
      stack_.pop_back();
      if (n < bvh_.leaf_count) {
        const std::uint32_t id = bvh_.nodes[n].left;
        out_.triangles.push_back(triangles_[id]);
        out_.triangle_ids.push_back(id);
      } else {
        stack_.push_back(bvh_.nodes[n].right);
        stack_.push_back(bvh_.nodes[n].left);
      }
    }
  }

  const BinaryBvh& bvh_;
  const CollapseResult& collapsed_;
  std::span<const gpu::Triangle> triangles_;
  std::uint32_t arity_;
  WideBvh out_;
  std::vector<std::uint32_t> stack_;
};

}  // namespace

WideBvh widen(const BinaryBvh& bvh, const CollapseResult& collapsed,
              std::span<const gpu::Triangle> triangles, std::uint32_t arity) {
  return WideConverter(bvh, collapsed, triangles, arity).run();
}

}  // namespace wbvh::cpu
