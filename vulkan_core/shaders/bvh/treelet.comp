#version 460
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
// Treelet restructuring of the finished PLOC++ tree (bvh/README.md, after
// step 3; Karras & Aila 2013): bottom-up walks from the starts that
// treelet_parents.comp listed, the second walk to arrive at a node processes
// it (no waiting, as collapse.comp), so every node below it is final. Each
// node's treelet of up to p.leaves entries gets the topology of least area
// (dynamic programming over its subsets, by the whole subgroup); the boxes
// and leaf-collapse values of the nodes it rewrites and walks are
// recomputed, and PLOC++'s openable count corrected by the changes.
#define WBVH_WORKGROUP_SPECIALIZED  // a subgroup (device_build.cpp)
#extension GL_KHR_shader_subgroup_basic : require
#extension GL_KHR_shader_subgroup_ballot : require
#extension GL_KHR_shader_subgroup_vote : require
#extension GL_KHR_shader_subgroup_arithmetic : require
#include "bvh/common.glsl"
#include "bvh/treelet.glsl"

layout(std430, binding = 0) coherent buffer Nodes { uvec4 nodes[]; };
layout(std430, binding = 1) readonly buffer Parents { uint parents[]; };
layout(std430, binding = 2) coherent buffer Visits { uint visits[]; };  // per internal node, zeroed
layout(std430, binding = 3) coherent buffer Collapse { uvec2 collapse[]; };
layout(std430, binding = 4) coherent buffer Globals { uint g[]; };
layout(std430, binding = 5) readonly buffer Starts { uint starts[]; };  // treelet_parents.comp
layout(push_constant) uniform Push { TreeletParams p; };

// Lanes that run in lockstep (CPU drivers) need no execution barrier
// between writing the shared table and reading others' entries.
layout(constant_id = 1) const bool kLanesInLockstep = false;
void sync_lanes() {
  subgroupMemoryBarrierShared();
  subgroupMemoryBarrierBuffer();
  if (!kLanesInLockstep) subgroupBarrier();
}

const uint kLeaves = WBVH_TREELET_MAX_LEAVES;
const uint kSubsets = 1u << kLeaves;

vec3 lo_of(uint n) { return uintBitsToFloat(nodes[2u * n].xyz); }
vec3 hi_of(uint n) { return uintBitsToFloat(nodes[2u * n + 1u].xyz); }
// The area by which a treelet entry is opened; -1 for a triangle, never opened.
float opening_area(uint n) { return n < p.leaf_count ? -1.0 : box_area(lo_of(n), hi_of(n)); }

// Box and collapse values of internal node n from its children.
void update(uint n) {
  const uint left = nodes[2u * n].w, right = nodes[2u * n + 1u].w;
  const vec3 lo = box_min(lo_of(left), lo_of(right)), hi = box_max(hi_of(left), hi_of(right));
  nodes[2u * n] = uvec4(floatBitsToUint(lo), left);
  nodes[2u * n + 1u] = uvec4(floatBitsToUint(hi), right);
  const float a = box_area(lo, hi);
  const uvec2 before = collapse[n];
  const uvec2 values = collapse_values(a, collapse[left], collapse[right], p.ct, p.ci, p.max_leaf_size);
  collapse[n] = values;
  const bool was_openable = (before.y & WBVH_COLLAPSIBLE) == 0u, openable = (values.y & WBVH_COLLAPSIBLE) == 0u;
  if (was_openable != openable) atomicAdd(g[WBVH_PG_PLOC_OPENABLE], openable ? 1u : 0xFFFFFFFFu);
}

// Per subset of the treelet entries (bit i: entry i), its least cost: a
// table per subgroup (the workgroup is meant to be one; room for a subgroup
// per invocation).
shared float best_table[kSubsets * WBVH_WORKGROUP];
float best(uint s) { return best_table[gl_SubgroupID * kSubsets + s]; }
void set_best(uint s, float cost) { best_table[gl_SubgroupID * kSubsets + s] = cost; }

// The cheapest split of subset s (2+ entries) into q, the part holding its
// lowest entry, and s ^ q: the first minimum of best[q] + best[s ^ q] with q
// in decreasing order.
uint best_split(uint s, out float cheapest) {
  const uint lowest = s & (~s + 1u), rest = s ^ lowest;
  cheapest = uintBitsToFloat(0x7F800000u);  // +infinity
  uint chosen = 0u;
  for (uint r = rest;;) {
    r = (r - 1u) & rest;  // the subsets of rest below rest, decreasing, down to 0
    const uint q = r | lowest;
    precise float c = best(q) + best(s ^ q);
    if (c < cheapest) {
      cheapest = c;
      chosen = q;
    }
    if (r == 0u) break;
  }
  return chosen;
}

// The low bits of `bits` deposited into the set bits of `mask`, in order.
uint deposit(uint bits, uint mask) {
  uint deposited = 0u;
  for (uint m = mask; m != 0u; m &= m - 1u, bits >>= 1u)
    if ((bits & 1u) != 0u) deposited |= m & (~m + 1u);
  return deposited;
}

// best_split by the whole subgroup (lanes ranked 0..lanes-1): the lanes take
// the q of the decreasing order in turn, and the first minimum is the least
// (cost, position) over the lanes' own first minima.
uint subgroup_best_split(uint s, uint lane, uint lanes, out float cheapest) {
  const uint lowest = s & (~s + 1u), rest = s ^ lowest;
  const uint count = (1u << bitCount(rest)) - 1u;  // the subsets of rest but rest itself
  float mine = uintBitsToFloat(0x7F800000u);  // +infinity
  uint at = 0xFFFFFFFFu;
  // r: the t-th largest subset of rest, stepping down `lanes` places at a
  // time (a subtraction within rest's bits: the borrows pass its gaps).
  const uint step = deposit(lanes, rest);
  uint r = deposit(count - 1u - min(lane, count - 1u), rest);
  for (uint t = lane; t < count; t += lanes, r = (r - step) & rest) {
    const uint q = r | lowest;
    precise float c = best(q) + best(s ^ q);
    if (c < mine) {
      mine = c;
      at = t;
    }
  }
  cheapest = subgroupMin(mine);
  const uint first = subgroupMin(mine == cheapest ? at : 0xFFFFFFFFu);
  return first == 0xFFFFFFFFu ? 0u : deposit(count - 1u - first, rest) | lowest;  // none below +infinity: 0
}

// The next larger subset with as many entries as s (Gosper's hack).
uint next_of_same_size(uint s) {
  const uint lowest = s & (~s + 1u), carried = s + lowest;
  return (((carried ^ s) >> 2u) >> findLSB(lowest)) | carried;
}

// Called by the whole subgroup with the same root (Karras & Aila run a
// treelet on a warp): the subsets of each size are spread over the lanes,
// each subset's split searched by one lane in the reference's order, so the
// costs are the reference's whatever the subgroup size.
// Arrays are indexed only in loops of constant bounds, unrolled: CPU drivers
// keep them in registers then, not in per-lane memory.
void restructure(uint root) {
  uint entries[kLeaves];
  float opening[kLeaves];  // an entry's area, -1 for a triangle (never opened)
  uint internals[kLeaves - 1u];
  entries[0] = nodes[2u * root].w;
  entries[1] = nodes[2u * root + 1u].w;
  opening[0] = opening_area(entries[0]);
  opening[1] = opening_area(entries[1]);
  internals[0] = root;
  uint k = 2u;
  while (k < p.leaves) {
    uint largest = k;
    float largest_area = -1.0;
    [[unroll]] for (uint e = 0u; e < kLeaves; ++e) {
      if (e < k && opening[e] > largest_area) {  // the first of the largest
        largest = e;
        largest_area = opening[e];
      }
    }
    if (largest == k) break;
    uint opened = 0u;
    [[unroll]] for (uint e = 0u; e < kLeaves; ++e)
      if (e == largest) opened = entries[e];
    [[unroll]] for (uint e = 1u; e < kLeaves - 1u; ++e)
      if (e == k - 1u) internals[e] = opened;
    const uint left = nodes[2u * opened].w, right = nodes[2u * opened + 1u].w;
    const float left_area = opening_area(left), right_area = opening_area(right);
    [[unroll]] for (uint e = 0u; e < kLeaves; ++e) {
      if (e == largest) {
        entries[e] = left;
        opening[e] = left_area;
      } else if (e == k) {
        entries[e] = right;
        opening[e] = right_area;
      }
    }
    ++k;
  }
  if (k < 3u) return;

  // The lanes present (the workgroup may fill a subgroup partly), ranked.
  const uvec4 present = subgroupBallot(true);
  const uint lane = subgroupBallotExclusiveBitCount(present), lanes = subgroupBallotBitCount(present);
  vec3 entry_lo[kLeaves], entry_hi[kLeaves];
  const uint full = (1u << k) - 1u;
  [[unroll]] for (uint i = 0u; i < kLeaves; ++i) {
    if (i >= k) break;
    entry_lo[i] = lo_of(entries[i]);
    entry_hi[i] = hi_of(entries[i]);
    if (i % lanes == lane) set_best(1u << i, 0.0);
  }
  for (uint size = 2u; size < k; ++size) {
    sync_lanes();  // every subset of `size` entries needs only smaller ones, all final
    uint s = (1u << size) - 1u;
    for (uint j = 0u; j < lane && s <= full; ++j) s = next_of_same_size(s);
    while (s <= full) {
      vec3 lo = vec3(uintBitsToFloat(0x7F800000u)), hi = -lo;  // +-infinity
      [[unroll]] for (uint i = 0u; i < kLeaves; ++i) {
        if ((s & (1u << i)) == 0u) continue;
        lo = box_min(lo, entry_lo[i]);
        hi = box_max(hi, entry_hi[i]);
      }
      float cheapest;
      best_split(s, cheapest);
      precise float total = box_area(lo, hi) + cheapest;
      set_best(s, total);
      for (uint j = 0u; j < lanes && s <= full; ++j) s = next_of_same_size(s);
    }
  }
  // All entries: one subset, its splits spread over the lanes.
  sync_lanes();
  vec3 lo = vec3(uintBitsToFloat(0x7F800000u)), hi = -lo;  // +-infinity
  [[unroll]] for (uint i = 0u; i < kLeaves; ++i) {
    if (i >= k) break;
    lo = box_min(lo, entry_lo[i]);
    hi = box_max(hi, entry_hi[i]);
  }
  float cheapest;
  subgroup_best_split(full, lane, lanes, cheapest);
  precise float total = box_area(lo, hi) + cheapest;
  precise float built = 0.0;  // the treelet's internal areas as it stands
  [[unroll]] for (uint i = 0u; i < kLeaves - 1u; ++i)
    if (i + 1u < k) built += box_area(lo_of(internals[i]), hi_of(internals[i]));
  if (!(total < built)) return;

  // Breadth-first from the root: (subset, node), children in order.
  const bool writer = subgroupElect();
  uvec2 queue[kLeaves - 1u];
  queue[0] = uvec2(full, root);
  uint queued = 1u, used = 1u;
  for (uint front = 0u; front < queued; ++front) {
    const uint s = queue[front].x, node = queue[front].y;
    float unused;
    const uint q = subgroup_best_split(s, lane, lanes, unused);
    const uint parts[2] = uint[2](q, s ^ q);
    uint children[2];
    for (uint c = 0u; c < 2u; ++c) {
      if ((parts[c] & (parts[c] - 1u)) == 0u) {
        const uint entry = findLSB(parts[c]);
        [[unroll]] for (uint e = 0u; e < kLeaves; ++e)
          if (e == entry) children[c] = entries[e];
      } else {
        [[unroll]] for (uint e = 1u; e < kLeaves - 1u; ++e)
          if (e == used) children[c] = internals[e];
        ++used;
        queue[queued++] = uvec2(parts[c], children[c]);
      }
    }
    if (writer) {
      nodes[2u * node].w = children[0];
      nodes[2u * node + 1u].w = children[1];
    }
  }
  // The queue reversed has children first.
  if (writer)
    for (uint i = queued; i-- > 0u;) update(queue[i].y);
}

void main() {
  if (!ploc_finished(g[WBVH_PG_PLOC_ITERATIONS], g[WBVH_PG_PLOC_COUNT], g[WBVH_PG_PLOC_COUNT + 1u])) return;
  // Treelets at the nodes of `least` triangles or more, all of whose
  // ancestors have as many. A walk starts at each node below `least` whose
  // parent is not (listed before any treelet changed the tree): the others
  // are as PLOC++ built them, unless a treelet above rebuilds them. Each
  // lane walks from its stripe of the starts in turn.
  const uint start_count = starts[0];
  const uint first = min(global_index() * p.stripe, start_count);
  const uint end = min(first + p.stripe, start_count);
  uint next = first, node = 0u;
  bool walking = false;
  // Subgroup-uniform: every lane takes part in its lanes' restructuring.
  while (subgroupAny(walking || next < end)) {
    if (!walking && next < end) {
      node = starts[1u + next++];
      walking = true;
    }
    bool arrived = false;
    if (walking) {
      const uint parent = parents[node];
      memoryBarrierBuffer();
      if (atomicAdd(visits[parent - p.leaf_count], 1u) == 0u) {
        walking = false;  // the sibling finishes it
      } else {
        memoryBarrierBuffer();
        update(parent);
        node = parent;
        arrived = true;
        walking = node != p.root;
      }
    }
    // The nodes reached this step, one at a time (no two on one path: each
    // waits for its whole subtree).
    sync_lanes();
    while (subgroupAny(arrived)) {
      const uint root = subgroupMin(arrived ? node : 0xFFFFFFFFu);
      if (arrived && node == root) arrived = false;
      restructure(root);
      sync_lanes();
    }
  }
}
