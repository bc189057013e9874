// The CWBVH encoder's per-entry work (bvh/cwbvh_encode.h), shared by
// cwbvh_encode.comp (persistent) and cwbvh_encode_level.comp (a dispatch
// per level): the same nodes as the host encoder (nodes/cwbvh.cpp), bit for
// bit. Its double arithmetic is the host's, written so that every rounding
// is one the Vulkan spec fixes (add, sub, mul, floor, ceil, conversions):
// divisions by the grid step are multiplications by an exact power of two,
// and the decode's fma(q, step, origin) is a double sum of an exact product
// rounded once to float (the same value: see decode_plane). Box unions are
// compares and selects (bvh/common.glsl), so signed zeros pick the operand
// the host's std::min/std::max pick. The includer defines
// WBVH_GLOBALS_BINDING (5) and includes bvh/common.glsl first.
#define kWideWords WBVH_WIDE_NODE_WORDS(kCwbvhArity)
#define kMaxQ 255u

layout(std430, binding = 0) readonly buffer WideNodes { uint wide[]; };
layout(std430, binding = 1) readonly buffer WideTriangles { Triangle wide_triangles[]; };
// The levels' entries (CWBVH node, wide child ref: an internal one names a
// wide node, a leaf one a leaf that becomes a node of its own), two lists of
// `capacity` by parity.
layout(std430, binding = 2) coherent buffer Levels { uvec2 levels[]; };
layout(std430, binding = 3) writeonly buffer CwbvhNodes { uvec4 cwbvh[]; };  // kCwbvhNodeWords / 4 per node
// The wide position of each CWBVH triangle, which cwbvh_triangles.comp
// replaces by its original index once it has copied the triangle.
layout(std430, binding = 4) writeonly buffer CwbvhSources { uint cwbvh_sources[]; };
layout(push_constant) uniform Push { CwbvhEncodeParams p; };
#include "bvh/lookback.glsl"

const uint kKindNode = 0u, kKindLeafNode = 1u, kKindLeaf = 2u;

uint leaf_count_of(uint ref) { return (ref >> kLeafCountShift) & kLeafCountMask; }
uint parts_of(uint triangles) { return (triangles + kCwbvhMaxLeafTriangles - 1u) / kCwbvhMaxLeafTriangles; }

// Wide node n's children that become nodes of their own (bit c): while its
// leaves' parts and internal children need more than 8 slots, the leaf of
// the most parts, the first of them (nodes/cwbvh.cpp, children_of).
uint leaf_node_mask(uint n) {
  const uint base = n * kWideWords, count = wide[base + kWideCountWord];
  uint slots = 0u;
  for (uint c = 0u; c < count; ++c) {
    const uint ref = wide[base + kWideHeaderWords + c * kWideChildWords + kChildRefWord];
    slots += (ref & kLeafFlag) != 0u ? parts_of(leaf_count_of(ref)) : 1u;
  }
  uint mask = 0u;
  while (slots > kCwbvhArity) {
    uint largest = 0u, largest_parts = 0u;
    for (uint c = 0u; c < count; ++c) {
      const uint ref = wide[base + kWideHeaderWords + c * kWideChildWords + kChildRefWord];
      const uint parts = parts_of(leaf_count_of(ref));
      if ((ref & kLeafFlag) != 0u && (mask & (1u << c)) == 0u && parts > largest_parts) {
        largest = c;
        largest_parts = parts;
      }
    }
    mask |= 1u << largest;
    slots -= largest_parts - 1u;
  }
  return mask;
}

// (internal children, leaf triangles) of the node of entry ref.
uvec2 entry_counts(uint ref) {
  if ((ref & kLeafFlag) != 0u) return uvec2(0u, leaf_count_of(ref));
  const uint base = ref * kWideWords, count = wide[base + kWideCountWord], mask = leaf_node_mask(ref);
  uvec2 sums = uvec2(0u);
  for (uint c = 0u; c < count; ++c) {
    const uint child = wide[base + kWideHeaderWords + c * kWideChildWords + kChildRefWord];
    const bool leaf = (child & kLeafFlag) != 0u && (mask & (1u << c)) == 0u;
    sums += leaf ? uvec2(0u, leaf_count_of(child)) : uvec2(1u, 0u);
  }
  return sums;
}

// The children of one CWBVH node, in the host's child order.
uint child_count;
uint child_kind[kCwbvhArity], child_ref[kCwbvhArity];  // ref: wide node, or a leaf ref (first, count)
vec3 child_lo[kCwbvhArity], child_hi[kCwbvhArity];

void add_child(uint kind, uint ref, vec3 lo, vec3 hi) {
  child_kind[child_count] = kind;
  child_ref[child_count] = ref;
  child_lo[child_count] = lo;
  child_hi[child_count] = hi;
  ++child_count;
}

// The leaf of `count` triangles from `first` as parts of at most
// kCwbvhMaxLeafTriangles, each boxed by its triangles.
void add_leaf_parts(uint first, uint count) {
  for (uint start = first; start < first + count; start += kCwbvhMaxLeafTriangles) {
    const uint end = min(start + kCwbvhMaxLeafTriangles, first + count);
    vec3 lo = vec3(0.0), hi = vec3(0.0);
    for (uint t = start; t < end; ++t) {
      const Triangle tri = wide_triangles[t];
      const vec3 v0 = vec3(tri.v0x, tri.v0y, tri.v0z), v1 = vec3(tri.v1x, tri.v1y, tri.v1z),
                 v2 = vec3(tri.v2x, tri.v2y, tri.v2z);
      const vec3 t_lo = box_min(box_min(v0, v1), v2), t_hi = box_max(box_max(v0, v1), v2);
      lo = t == start ? t_lo : box_min(lo, t_lo);
      hi = t == start ? t_hi : box_max(hi, t_hi);
    }
    add_child(kKindLeaf, kLeafFlag | ((end - start) << kLeafCountShift) | start, lo, hi);
  }
}

void gather_children(uint ref, out uint split_into_slots, out uint split_into_nodes) {
  child_count = 0u;
  for (uint c = 0u; c < kCwbvhArity; ++c) child_lo[c] = child_hi[c] = vec3(0.0);  // the unused children's costs
  split_into_slots = 0u;
  split_into_nodes = 0u;
  if ((ref & kLeafFlag) != 0u) {
    add_leaf_parts(ref & kLeafFirstMask, leaf_count_of(ref));
    return;
  }
  const uint base = ref * kWideWords, count = wide[base + kWideCountWord], mask = leaf_node_mask(ref);
  split_into_nodes = bitCount(mask);
  for (uint c = 0u; c < count; ++c) {
    const uint word = base + kWideHeaderWords + c * kWideChildWords;
    const uint child = wide[word + kChildRefWord];
    const vec3 lo = uintBitsToFloat(uvec3(wide[word + kChildMinWord], wide[word + kChildMinWord + 1u],
                                          wide[word + kChildMinWord + 2u]));
    const vec3 hi = uintBitsToFloat(uvec3(wide[word + kChildMaxWord], wide[word + kChildMaxWord + 1u],
                                          wide[word + kChildMaxWord + 2u]));
    if ((child & kLeafFlag) == 0u) {
      add_child(kKindNode, child, lo, hi);
    } else if ((mask & (1u << c)) != 0u) {
      add_child(kKindLeafNode, child, lo, hi);
    } else {
      if (leaf_count_of(child) > kCwbvhMaxLeafTriangles) ++split_into_slots;
      add_leaf_parts(child & kLeafFirstMask, leaf_count_of(child));
    }
  }
}

// The octant heuristic's cost of child c in slot s (nodes/cwbvh.cpp,
// assign_slots): the three axes' terms added in order, as the host does.
double slot_cost(dvec3 offset, uint s) {
  precise double cost = 0.0lf;
  for (uint a = 0u; a < 3u; ++a) cost += offset[a] * (((s >> a) & 1u) != 0u ? -1.0lf : 1.0lf);
  return cost;
}

// slot_of[c]: greedily the cheapest free (child, slot) pair first, ties to
// the lower child, then slot. Loops run to kCwbvhArity (the unused children
// masked), so that a compiler can unroll them and keep the arrays in
// registers: CPU drivers turn a varying index into a loop over the lanes.
void assign_slots(out uint slot_of[kCwbvhArity]) {
  vec3 lo = child_lo[0], hi = child_hi[0];
  for (uint c = 0u; c < kCwbvhArity; ++c) {
    if (c >= child_count) break;
    lo = box_min(lo, child_lo[c]);
    hi = box_max(hi, child_hi[c]);
  }
  precise dvec3 centre = 0.5lf * (dvec3(lo) + dvec3(hi));
  double cost[kCwbvhArity * kCwbvhArity];
  for (uint c = 0u; c < kCwbvhArity; ++c) {
    precise dvec3 child_centre = 0.5lf * (dvec3(child_lo[c]) + dvec3(child_hi[c]));
    precise dvec3 offset = child_centre - centre;
    for (uint s = 0u; s < kCwbvhArity; ++s) cost[c * kCwbvhArity + s] = slot_cost(offset, s);
  }
  const uint used = (1u << child_count) - 1u;
  uint done = ~used, taken = 0u;
  for (uint c = 0u; c < kCwbvhArity; ++c) slot_of[c] = 0u;
  for (uint round = 0u; round < kCwbvhArity; ++round) {
    if (round >= child_count) break;
    double best = packDouble2x32(uvec2(0u, 0x7FF00000u));  // +infinity
    uint best_child = 0u, best_slot = 0u;
    for (uint c = 0u; c < kCwbvhArity; ++c) {
      for (uint s = 0u; s < kCwbvhArity; ++s) {
        const double cost_cs = cost[c * kCwbvhArity + s];
        if (((done >> c) & 1u) == 0u && ((taken >> s) & 1u) == 0u && !(cost_cs >= best)) {
          best = cost_cs;
          best_child = c;
          best_slot = s;
        }
      }
    }
    done |= 1u << best_child;
    taken |= 1u << best_slot;
    for (uint c = 0u; c < kCwbvhArity; ++c) slot_of[c] = c == best_child ? best_slot : slot_of[c];
  }
}

// The grid step 2^(e-127) (e in [1, 254]) as a double, and its inverse.
double step_of(uint e) { return packDouble2x32(uvec2(0u, (e + (1023u - 127u)) << 20)); }
double inverse_step_of(uint e) { return packDouble2x32(uvec2(0u, (1023u + 127u - e) << 20)); }

// The traversal's decode fma(float(q), step, origin) in float: q * step is
// exact (8 by 1 significant bits), and the double sum with origin is exact
// unless their bits lie more than 53 apart, where the smaller is far below
// the float result's rounding point; so its one rounding to float is the fma's.
float decode_plane(uint q, uint e, float origin) {
  precise double sum = double(q) * step_of(e) + double(origin);
  return float(sum);
}

// quantize_interval of nodes/quantize.cpp.
bool quantize_interval(float lo, float hi, float origin, uint e, out uint q_lo, out uint q_hi) {
  precise double offset_lo = (double(lo) - double(origin)) * inverse_step_of(e);
  precise double offset_hi = (double(hi) - double(origin)) * inverse_step_of(e);
  const double scaled_lo = floor(offset_lo), scaled_hi = ceil(offset_hi);
  q_lo = 0u;
  q_hi = 0u;
  if (scaled_hi > double(kMaxQ)) return false;
  q_lo = scaled_lo > 0.0lf ? uint(scaled_lo) : 0u;
  q_hi = scaled_hi > 0.0lf ? uint(scaled_hi) : 0u;
  while (q_lo > 0u && decode_plane(q_lo, e, origin) > lo) --q_lo;
  while (decode_plane(q_hi, e, origin) < hi) {
    if (q_hi == kMaxQ) return false;
    ++q_hi;
  }
  return true;
}

// quantize_axis of nodes/quantize.cpp for axis a of the children: the
// smallest step whose 255 steps span [origin, top] (the host starts from
// ilogb(extent / 255); starting from the extent's own binary exponent less
// 8, never above that, reaches the same one), then larger ones until every
// child fits. Returns 255 where none below 255 does (the host throws).
uint quantize_axis(uint a, float origin, float top, out uint q_lo[kCwbvhArity], out uint q_hi[kCwbvhArity]) {
  precise double extent = double(top) - double(origin);
  uint e = 1u;
  if (extent > 0.0lf) {
    const int binary_exponent = int((unpackDouble2x32(extent).y >> 20) & 0x7FFu) - 1023;
    e = uint(clamp(binary_exponent - 8 + 127, 1, 254));
  }
  while (e < 254u && double(kMaxQ) * step_of(e) < extent) ++e;
  for (uint c = 0u; c < kCwbvhArity; ++c) q_lo[c] = q_hi[c] = 0u;
  for (; e <= 254u; ++e) {
    bool fits = true;
    for (uint c = 0u; c < kCwbvhArity; ++c)
      if (c < child_count && fits) fits = quantize_interval(child_lo[c][a], child_hi[c][a], origin, e, q_lo[c], q_hi[c]);
    if (fits) return e;
  }
  return 255u;
}

// Counts of the encoding's statistics (Cwbvh in nodes/cwbvh.h) a lane adds
// to the globals at its end.
uvec2 split_counts = uvec2(0u);                            // (into slots, into nodes)
uint slot_histogram[kCwbvhMaxLeafTriangles + 1u] = uint[](0u, 0u, 0u, 0u);

// CWBVH node `index` of entry ref; its internal children get nodes from
// next_base + next on and join the next level, its leaves triangles from
// `first` on.
void write_node(uint index, uint ref, inout uint next, inout uint first, uint next_base, uint next_list) {
  uvec2 splits;
  gather_children(ref, splits.x, splits.y);
  split_counts += splits;
  uint slot_of[kCwbvhArity];
  assign_slots(slot_of);

  uint w[kCwbvhNodeWords];
  for (uint k = 0u; k < kCwbvhNodeWords; ++k) w[k] = 0u;
  w[kCwbvhChildBaseWord] = next_base + next;
  w[kCwbvhTriangleBaseWord] = first;
  uint imask = 0u, triangle_offset = 0u;
  for (uint s = 0u; s < kCwbvhArity; ++s) {
    uint c = kCwbvhArity;  // the child in slot s, if any
    for (uint k = 0u; k < kCwbvhArity; ++k) c = k < child_count && slot_of[k] == s ? k : c;
    if (c == kCwbvhArity) continue;
    uint kind = 0u, ref = 0u;
    for (uint k = 0u; k < kCwbvhArity; ++k) {
      kind = k == c ? child_kind[k] : kind;
      ref = k == c ? child_ref[k] : ref;
    }
    uint meta;
    if (kind == kKindLeaf) {
      const uint count = leaf_count_of(ref), source = ref & kLeafFirstMask;
      meta = (((1u << count) - 1u) << kCwbvhMetaCountShift) | triangle_offset;
      for (uint t = 0u; t < count; ++t) cwbvh_sources[first + triangle_offset + t] = source + t;
      triangle_offset += count;
      slot_histogram[1] += count == 1u ? 1u : 0u;
      slot_histogram[2] += count == 2u ? 1u : 0u;
      slot_histogram[3] += count == 3u ? 1u : 0u;
    } else {
      meta = kCwbvhMetaInternal + s;
      imask |= 1u << s;
      levels[next_list + next] = uvec2(next_base + next, ref);
      ++next;
    }
    w[kCwbvhMetaWord + s / 4u] |= meta << (8u * (s % 4u));
  }
  first += triangle_offset;
  w[kCwbvhInfoWord] = imask << kCwbvhImaskShift;
  for (uint a = 0u; a < 3u; ++a) {
    float origin = child_lo[0][a], top = child_hi[0][a];
    for (uint c = 1u; c < kCwbvhArity; ++c) {
      if (c >= child_count) break;
      origin = child_lo[c][a] < origin ? child_lo[c][a] : origin;
      top = top < child_hi[c][a] ? child_hi[c][a] : top;
    }
    uint q_lo[kCwbvhArity], q_hi[kCwbvhArity];
    const uint e = quantize_axis(a, origin, top, q_lo, q_hi);
    if (e > 254u) atomicMax(g[WBVH_PG_CWBVH_FAILED_NODE], ~index);  // the smallest failed index
    w[kCwbvhOriginWord + a] = floatBitsToUint(origin);
    w[kCwbvhInfoWord] |= (e & 0xFFu) << (kQuantizedExponentShift * a);
    uvec2 lo_plane = uvec2(0u), hi_plane = uvec2(0u);  // byte s: slot s
    for (uint c = 0u; c < kCwbvhArity; ++c) {
      if (c >= child_count) break;
      const uint shift = 8u * (slot_of[c] % 4u);
      const bool high = slot_of[c] >= 4u;
      lo_plane |= uvec2(high ? 0u : q_lo[c] << shift, high ? q_lo[c] << shift : 0u);
      hi_plane |= uvec2(high ? 0u : q_hi[c] << shift, high ? q_hi[c] << shift : 0u);
    }
    w[kCwbvhPlaneWord + kCwbvhPlaneWords * a] = lo_plane.x;
    w[kCwbvhPlaneWord + kCwbvhPlaneWords * a + 1u] = lo_plane.y;
    w[kCwbvhPlaneWord + kCwbvhPlaneWords * (3u + a)] = hi_plane.x;
    w[kCwbvhPlaneWord + kCwbvhPlaneWords * (3u + a) + 1u] = hi_plane.y;
  }
  for (uint k = 0u; k < kCwbvhNodeWords / 4u; ++k)
    cwbvh[index * (kCwbvhNodeWords / 4u) + k] = uvec4(w[4u * k], w[4u * k + 1u], w[4u * k + 2u], w[4u * k + 3u]);
}

// A lane's statistics into the globals, once, at its end.
void flush_statistics() {
  if (split_counts.x != 0u) atomicAdd(g[WBVH_PG_CWBVH_SPLIT_INTO_SLOTS], split_counts.x);
  if (split_counts.y != 0u) atomicAdd(g[WBVH_PG_CWBVH_SPLIT_INTO_NODES], split_counts.y);
  for (uint k = 1u; k <= kCwbvhMaxLeafTriangles; ++k)
    if (slot_histogram[k] != 0u) atomicAdd(g[WBVH_PG_CWBVH_HISTOGRAM + k], slot_histogram[k]);
}
