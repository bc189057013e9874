#include "bvh/cpu/postorder.h"

namespace wbvh::cpu {

std::vector<std::uint32_t> postorder(const BinaryBvh& bvh) {
  std::vector<std::uint32_t> order;
  order.reserve(bvh.nodes.size());
  // Reversed "node, right, left" preorder is "left, right, node" postorder.
  std::vector<std::uint32_t> stack{bvh.root};
  while (!stack.empty()) {
    const std::uint32_t n = stack.back();
    stack.pop_back();
    order.push_back(n);
    if (n >= bvh.leaf_count) {
      stack.push_back(bvh.nodes[n].left);
      stack.push_back(bvh.nodes[n].right);
    }
  }
  return {order.rbegin(), order.rend()};
}

}  // namespace wbvh::cpu
