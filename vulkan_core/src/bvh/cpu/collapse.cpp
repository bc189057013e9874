#include "bvh/cpu/aabb.h"
#include "bvh/cpu/postorder.h"
#include "bvh/cpu/reference.h"

namespace wbvh::cpu {

CollapseResult collapse(const BinaryBvh& bvh, float ct, float ci, std::uint32_t max_leaf_size) {
  CollapseResult result;
  result.collapsible.assign(bvh.nodes.size(), 0);
  result.prim_count.assign(bvh.nodes.size(), 0);
  result.cost.assign(bvh.nodes.size(), 0.0f);
  for (std::uint32_t node : postorder(bvh)) {
    const gpu::BinaryNode& b = bvh.nodes[node];
    const float a = area(node_box(b));
    if (node < bvh.leaf_count) {
      result.collapsible[node] = 1;
      result.prim_count[node] = 1;
      result.cost[node] = ci * a;
      continue;
    }
    const std::uint32_t prims = result.prim_count[b.left] + result.prim_count[b.right];
    const float keep = ct * a + (result.cost[b.left] + result.cost[b.right]);
    const float leaf = (ci * a) * static_cast<float>(prims);
    const bool collapsible = prims <= max_leaf_size && leaf <= keep;
    result.collapsible[node] = collapsible ? 1 : 0;
    result.prim_count[node] = prims;
    result.cost[node] = collapsible ? leaf : keep;
  }
  return result;
}

}  // namespace wbvh::cpu
