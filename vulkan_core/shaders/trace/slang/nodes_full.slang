// Node decoding, full layout, in Slang: the twin of trace/nodes_full.glsl
// (child boxes as six floats each, layout.h).
__exported import intersect;
__exported import child_order;

static float3 full_child_lo(uint slot_word) {
  return float3(WideBvh.float_word(slot_word + kChildMinWord), WideBvh.float_word(slot_word + kChildMinWord + 1u),
                WideBvh.float_word(slot_word + kChildMinWord + 2u));
}
static float3 full_child_hi(uint slot_word) {
  return float3(WideBvh.float_word(slot_word + kChildMaxWord), WideBvh.float_word(slot_word + kChildMaxWord + 1u),
                WideBvh.float_word(slot_word + kChildMaxWord + 2u));
}

// Entry distances and references of the children of full node `index` for
// `ray`; returns the child count. Each child's box is loaded in the
// iteration before it is tested (every node has Node.kChildren slots, unused
// ones zero, so the load is in range).
uint open_full<Node : IWideNode>(RayState ray, uint index, inout ChildHits hits) {
  const uint kNodeWords = wide_node_words(Node.kChildren);
  const uint base = index * kNodeWords;
  const uint count = WideBvh.word(base + kWideCountWord);
  uint word = base + kWideHeaderWords;
  float3 next_lo = full_child_lo(word), next_hi = full_child_hi(word);
  uint next_ref = WideBvh.word(word + kChildRefWord);
  [ForceUnroll]
  for (uint c = 0u; c < Node.kChildren; ++c) {
    const float3 lo = next_lo, hi = next_hi;
    hits.ref[c] = next_ref;
    if (c + 1u < Node.kChildren) {
      word += kWideChildWords;
      next_lo = full_child_lo(word);
      next_hi = full_child_hi(word);
      next_ref = WideBvh.word(word + kChildRefWord);
    }
    const float e = ray.box_entry(lo, hi);
    hits.entry[c] = c < count ? e : kInfinity;
  }
  return count;
}
