#version 460
#extension GL_GOOGLE_include_directive : require
// Wide conversion, level part 1 (bvh/README.md, step 5): the children of
// each wide node of this level (open the largest-area openable entry until
// there are kArity), written into the wide node as boxes (their references
// follow in widen_write.comp), and how many internal children and leaf
// triangles the node has (scanned next). The arity is a specialization
// constant, so the entry list lives in registers.
#include "bvh/common.glsl"

layout(constant_id = 0) const uint kArity = 4u;
#define kNodeWords (kWideHeaderWords + kArity * kWideChildWords)

layout(std430, binding = 0) readonly buffer Level { uvec2 level[]; };  // (binary node, wide node)
layout(std430, binding = 1) readonly buffer Nodes { uvec4 nodes[]; };
layout(std430, binding = 2) readonly buffer Collapse { uvec2 collapse[]; };
// Per child slot: (binary node, 0 if it becomes a wide node, else its
// triangle count); kInvalidIndex for an unused slot.
layout(std430, binding = 3) writeonly buffer Children { uvec2 children[]; };
layout(std430, binding = 4) writeonly buffer InternalCounts { uint internal_counts[]; };
layout(std430, binding = 5) writeonly buffer TriangleCounts { uint triangle_counts[]; };
layout(std430, binding = 6) writeonly buffer WideNodes { uvec2 wide[]; };  // node sizes are even word counts
layout(push_constant) uniform Push { WidenParams p; };

struct Entry {
  uint node, left, right;
  uvec3 lo, hi;
  float area;
  bool openable;
  uint prims;
};

Entry load_entry(uint node) {
  const uvec4 a = nodes[2u * node], b = nodes[2u * node + 1u];
  const uint count = collapse[node].y;
  Entry entry;
  entry.node = node;
  entry.left = a.w;
  entry.right = b.w;
  entry.lo = a.xyz;
  entry.hi = b.xyz;
  entry.area = box_area(uintBitsToFloat(a.xyz), uintBitsToFloat(b.xyz));
  entry.openable = node >= p.leaf_count && (count & WBVH_COLLAPSIBLE) == 0u;
  entry.prims = count & ~WBVH_COLLAPSIBLE;
  return entry;
}

void main() {
  const uint e = global_index();
  if (e >= p.entries) return;
  // Every entry but a root that is not openable (N <= max leaf size)
  // starts from its two children.
  const uint root = level[e].x;
  const bool root_openable = root >= p.leaf_count && (collapse[root].y & WBVH_COLLAPSIBLE) == 0u;
  Entry list[kArity];
  list[0] = load_entry(root_openable ? nodes[2u * root].w : root);
  uint count = 1u;
  if (root_openable) {
    list[1] = load_entry(nodes[2u * root + 1u].w);
    count = 2u;
    // Each opening adds one entry, so opening c makes entry c (unrolled).
    for (uint c = 2u; c < kArity; ++c) {
      uint best = c;
      float best_area = 0.0;
      for (uint q = 0u; q < c; ++q) {
        if (list[q].openable && (best == c || list[q].area > best_area)) {
          best = q;
          best_area = list[q].area;
        }
      }
      if (count < c || best == c) continue;  // nothing left to open
      uint left = 0u, right = 0u;
      for (uint q = 0u; q < c; ++q) {
        left = q == best ? list[q].left : left;
        right = q == best ? list[q].right : right;
      }
      const Entry opened_left = load_entry(left);
      for (uint q = 0u; q < c; ++q)
        if (q == best) list[q] = opened_left;
      list[c] = load_entry(right);
      count = c + 1u;
    }
  }
  uint words[kNodeWords];
  words[kWideCountWord] = count;
  words[kWideReservedWord] = 0u;
  uint internal = 0u, triangles = 0u;
  for (uint c = 0u; c < kArity; ++c) {
    const uint word = kWideHeaderWords + c * kWideChildWords;
    const bool used = c < count;
    words[word + kChildMinWord] = used ? list[c].lo.x : 0u;
    words[word + (kChildMinWord + 1u)] = used ? list[c].lo.y : 0u;
    words[word + (kChildMinWord + 2u)] = used ? list[c].lo.z : 0u;
    words[word + kChildMaxWord] = used ? list[c].hi.x : 0u;
    words[word + (kChildMaxWord + 1u)] = used ? list[c].hi.y : 0u;
    words[word + (kChildMaxWord + 2u)] = used ? list[c].hi.z : 0u;
    words[word + kChildRefWord] = 0u;  // widen_write.comp writes the reference
    const uint leaf_prims = list[c].openable ? 0u : list[c].prims;
    children[e * kArity + c] = used ? uvec2(list[c].node, leaf_prims) : uvec2(kInvalidIndex, 0u);
    internal += used && list[c].openable ? 1u : 0u;
    triangles += used ? leaf_prims : 0u;
  }
  const uint base = level[e].y * (kNodeWords / 2u);
  for (uint k = 0u; k < kNodeWords / 2u; ++k) wide[base + k] = uvec2(words[2u * k], words[2u * k + 1u]);
  internal_counts[e] = internal;
  triangle_counts[e] = triangles;
}
