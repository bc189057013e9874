// The wide conversion's per-entry work (bvh/README.md, step 5), shared by
// widen.comp (persistent) and widen_level.comp (a dispatch per level).
// The includer defines WBVH_GLOBALS_BINDING (6) and includes
// bvh/common.glsl first.
layout(constant_id = WBVH_SPEC_WIDEN_ARITY) const uint kArity = WBVH_DEFAULT_ARITY;
#define kNodeWords (kWideHeaderWords + kArity * kWideChildWords)

layout(std430, binding = 0) readonly buffer Nodes { uvec4 nodes[]; };
layout(std430, binding = 1) readonly buffer Collapse { uvec2 collapse[]; };
// The levels' entries (binary node, wide node), two lists of `capacity` by parity.
layout(std430, binding = 2) coherent buffer Levels { uvec2 levels[]; };
// Per entry and child slot: (binary node, 0 if it becomes a wide node, else
// its triangle count); kInvalidIndex for an unused slot.
layout(std430, binding = 3) buffer Children { uvec2 children[]; };
layout(std430, binding = 4) writeonly buffer WideNodes { uvec2 wide[]; };  // node sizes are even word counts
// The binary node of each wide leaf, at its first triangle (leaf_triangles.comp).
layout(std430, binding = 5) writeonly buffer LeafRoots { uint leaf_roots[]; };
layout(push_constant) uniform Push { WidenParams p; };

struct Entry {
  uint node, left, right;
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
  entry.area = box_area(uintBitsToFloat(a.xyz), uintBitsToFloat(b.xyz));
  entry.openable = node >= p.leaf_count && (count & WBVH_COLLAPSIBLE) == 0u;
  entry.prims = count & ~WBVH_COLLAPSIBLE;
  return entry;
}

// The children of the wide node of binary node `root` into its slots of
// `children`; returns (internal children, leaf triangles).
uvec2 pick_children(uint e, uint root) {
  // Every entry but a root that is not openable (N <= max leaf size)
  // starts from its two children.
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
  uvec2 sums = uvec2(0u);
  for (uint c = 0u; c < kArity; ++c) {
    const bool used = c < count;
    const uint leaf_prims = list[c].openable ? 0u : list[c].prims;
    children[e * kArity + c] = used ? uvec2(list[c].node, leaf_prims) : uvec2(kInvalidIndex, 0u);
    sums += used ? uvec2(list[c].openable ? 1u : 0u, leaf_prims) : uvec2(0u);
  }
  return sums;
}

// Wide node `index` with the children picked for entry e; internal children
// get wide nodes from `next` on and join the next level, leaves get
// triangles from `first` on.
void write_node(uint e, uint index, inout uint next, inout uint first, uint next_base, uint next_list) {
  uint words[kNodeWords];
  words[kWideCountWord] = 0u;
  words[kWideReservedWord] = 0u;
  for (uint c = 0u; c < kArity; ++c) {
    const uvec2 child = children[e * kArity + c];
    const bool used = child.x != kInvalidIndex;
    const uint word = kWideHeaderWords + c * kWideChildWords;
    uvec4 lo = uvec4(0u), hi = uvec4(0u);
    uint ref = 0u;
    if (used) {
      lo = nodes[2u * child.x];
      hi = nodes[2u * child.x + 1u];
      words[kWideCountWord] = c + 1u;
      if (child.y == 0u) {
        ref = next_base + next;
        levels[next_list + next++] = uvec2(child.x, ref);
      } else {
        ref = kLeafFlag | (child.y << kLeafCountShift) | first;
        leaf_roots[first] = child.x;
        first += child.y;
      }
    }
    words[word + kChildMinWord] = used ? lo.x : 0u;
    words[word + (kChildMinWord + 1u)] = used ? lo.y : 0u;
    words[word + (kChildMinWord + 2u)] = used ? lo.z : 0u;
    words[word + kChildMaxWord] = used ? hi.x : 0u;
    words[word + (kChildMaxWord + 1u)] = used ? hi.y : 0u;
    words[word + (kChildMaxWord + 2u)] = used ? hi.z : 0u;
    words[word + kChildRefWord] = ref;
  }
  const uint base = index * (kNodeWords / 2u);
  for (uint k = 0u; k < kNodeWords / 2u; ++k) wide[base + k] = uvec2(words[2u * k], words[2u * k + 1u]);
}

