// PLOC++ steps 2-4 (bvh/README.md) over a stripe [s, e) of the cluster list,
// once every position's nearest neighbour is known: the lower end of a
// mutual pair creates a node, the higher one is removed. The includer
// declares `clusters`, `nodes`, `collapse`, `nearest` and `p` (PlocParams).

// (creators, removed positions) of the stripe.
uvec2 count_pairs(uint s, uint e) {
  uvec2 own = uvec2(0u);
  for (uint i = s; i < e; ++i) {
    const uint j = nearest[i];
    if (nearest[j] == i) own += j > i ? uvec2(1u, 0u) : uvec2(0u, 1u);
  }
  return own;
}

// The stripe's new nodes, from next_node + (creators before the stripe) on,
// with their leaf-collapse values (step 4: both children are older, so
// theirs are final), and its part of the next list, from s - (positions
// removed before it) on. Returns the openable nodes made.
uint merge_and_compact(uint list, uint next_list, uint next_node, uint s, uint e, uvec2 before) {
  uint merge = before.x, position = s - before.y, openable = 0u;
  for (uint i = s; i < e; ++i) {
    const uint j = nearest[i];
    const bool mutual = nearest[j] == i;
    if (mutual && j < i) continue;
    uint cluster = clusters[list + i];
    if (mutual) {
      const uint left = cluster, right = clusters[list + j], node = next_node + merge++;
      const vec3 lo = box_min(uintBitsToFloat(nodes[2u * left].xyz), uintBitsToFloat(nodes[2u * right].xyz));
      const vec3 hi = box_max(uintBitsToFloat(nodes[2u * left + 1u].xyz), uintBitsToFloat(nodes[2u * right + 1u].xyz));
      nodes[2u * node] = uvec4(floatBitsToUint(lo), left);
      nodes[2u * node + 1u] = uvec4(floatBitsToUint(hi), right);
      const uvec2 values = collapse_values(box_area(lo, hi), collapse[left], collapse[right], p.ct, p.ci,
                                           p.max_leaf_size);
      collapse[node] = values;
      openable += (values.y & WBVH_COLLAPSIBLE) == 0u ? 1u : 0u;
      cluster = node;
    }
    clusters[next_list + position++] = cluster;
  }
  return openable;
}
