// Node decoding, full layout (layout.h): child boxes as six floats each.
#ifndef WBVH_TRACE_NODES_FULL_GLSL
#define WBVH_TRACE_NODES_FULL_GLSL

#include "trace/intersect.glsl"

const uint kNodeWords = WBVH_WIDE_NODE_WORDS(ARITY);  // even: ARITY is even

// Children 2m and 2m + 1 of a node fill its words [2 + 14m, 16 + 14m):
// seven pairs, the header pair being pair 0. Each slot is its box (min, max)
// then its ref, the order layout.h asserts.
struct ChildPair {
  vec3 lo0, hi0;
  uint ref0;
  vec3 lo1, hi1;
  uint ref1;
};

ChildPair load_child_pair(uint node_first_pair, uint m) {
  const uint p = node_first_pair + kWideHeaderWords / 2u + kWideChildWords * m;
  const uvec2 a = node_pair(p), b = node_pair(p + 1u), c = node_pair(p + 2u), d = node_pair(p + 3u),
              e = node_pair(p + 4u), f = node_pair(p + 5u), g = node_pair(p + 6u);
  return ChildPair(uintBitsToFloat(uvec3(a, b.x)), uintBitsToFloat(uvec3(b.y, c)), d.x,
                   uintBitsToFloat(uvec3(d.y, e)), uintBitsToFloat(uvec3(f, g.x)), g.y);
}

// Entry distances and references of the children of `node_index`, full
// layout. Children are read two at a time (ARITY is even), the next two while
// the current two are tested; every node has ARITY slots, so the read is
// always in range. Unused slots are zero, and no child refers to node 0 (the
// root): a zero reference marks an unused slot, so the header's child count
// need not be read.
void open_full(uint node_index, out float entry[8], out uint ref[8]) {
  const uint first_pair = node_index * (kNodeWords / 2u);
  ChildPair next = load_child_pair(first_pair, 0u);
  [[unroll]] for (uint m = 0u; m < ARITY / 2u; ++m) {
    const ChildPair current = next;
    if (m + 1u < ARITY / 2u) next = load_child_pair(first_pair, m + 1u);
    const float e0 = box_entry(current.lo0, current.hi0), e1 = box_entry(current.lo1, current.hi1);
    entry[2u * m] = current.ref0 != 0u ? e0 : kInfinity;
    entry[2u * m + 1u] = current.ref1 != 0u ? e1 : kInfinity;
    ref[2u * m] = current.ref0;
    ref[2u * m + 1u] = current.ref1;
  }
}

#endif
