// Closest-hit traversal of the wide BVH (layout.h) by persistent threads with
// speculative while-while loops (Aila & Laine 2009), for any ARITY.
//
// Each lane owns one ray. The loop that fetches rays is subgroup-uniform:
// when fewer than FETCH_THRESHOLD lanes are busy, one lane takes a batch of
// ray indices with a single atomicAdd for all idle lanes. Lanes never wait on
// each other inside a loop of their own (that hangs on lockstep subgroups such
// as lavapipe's). Every loop that reads the BVH is subgroup-uniform and lanes
// without work read harmless data (the root, triangle 0) and discard it: a
// load under a divergent mask costs CPU drivers a mispredicted branch per
// lane, a full-mask load does not (about 15% less CPU time on lavapipe).
#ifndef WBVH_TRACE_TRAVERSAL_GLSL
#define WBVH_TRACE_TRAVERSAL_GLSL

#include "trace/resources.glsl"

const uint kNodeWords = kWideHeaderWords + ARITY * kWideChildWords;  // even: ARITY is even
// The quantized layout's sizes (layout.h), as specialization-constant expressions.
const uint kQuantizedBoxWords = (3u * ARITY + 3u) / 4u * 2u;
const uint kQuantizedNodeWords = kQuantizedHeaderWords + kQuantizedBoxWords + ARITY;
// Ize 2013, "Robust BVH Ray Traversal": scaling the exit distance by
// 1 + 2 * gamma(3) makes the slab test conservative under rounding.
const float kSlabPadding = 1.0000003576;
// Direction components below this are replaced by it (keeping the sign), so
// the reciprocal stays finite and a slab never computes 0 * inf = NaN.
const float kTinyDirection = 1e-30;

// --- The lane's ray -------------------------------------------------------
vec3 ray_origin, ray_dir, ray_inv_dir;
float ray_tmin, closest_t;
uint closest_triangle;
// Watertight test (Woop, Benthin & Wald 2013): the axis of the largest
// direction component becomes z, the others are sheared onto it.
uint shear_kx, shear_ky, shear_kz;
vec3 shear;

void setup_ray(Ray r) {
  ray_origin = vec3(r.ox, r.oy, r.oz);
  ray_dir = vec3(r.dx, r.dy, r.dz);
  ray_tmin = r.tmin;
  closest_t = r.tmax;
  closest_triangle = kInvalidIndex;
  const vec3 safe = mix(ray_dir, mix(vec3(kTinyDirection), vec3(-kTinyDirection), lessThan(ray_dir, vec3(0.0))),
                        lessThan(abs(ray_dir), vec3(kTinyDirection)));
  ray_inv_dir = 1.0 / safe;
  const vec3 a = abs(ray_dir);
  shear_kz = a.x > a.y ? (a.x > a.z ? 0u : 2u) : (a.y > a.z ? 1u : 2u);
  shear_kx = shear_kz == 2u ? 0u : shear_kz + 1u;
  shear_ky = shear_kx == 2u ? 0u : shear_kx + 1u;
  if (ray_dir[shear_kz] < 0.0) {  // keep the winding: swap the other two axes
    const uint k = shear_kx;
    shear_kx = shear_ky;
    shear_ky = k;
  }
  shear = vec3(ray_dir[shear_kx] / ray_dir[shear_kz], ray_dir[shear_ky] / ray_dir[shear_kz], 1.0 / ray_dir[shear_kz]);
}

// Normal of the triangle with edges e0 = v2 - v0, e1 = v0 - v1, e2 = v1 - v2
// whose components come from whichever of e0 x e1, e1 x e2 cancels less (as
// Embree's robust mode does): accurate for slivers, where one fixed pair of
// nearly parallel edges loses most digits.
vec3 stable_normal(vec3 e0, vec3 e1, vec3 e2) {
  precise const vec3 p01 = vec3(e0.z * e1.y, e0.x * e1.z, e0.y * e1.x);
  precise const vec3 p12 = vec3(e1.z * e2.y, e1.x * e2.z, e1.y * e2.x);
  precise const vec3 n01 = vec3(e0.y * e1.z, e0.z * e1.x, e0.x * e1.y) - p01;
  precise const vec3 n12 = vec3(e1.y * e2.z, e1.z * e2.x, e1.x * e2.y) - p12;
  return mix(n12, n01, lessThan(abs(p01), abs(p12)));
}

// Tests triangle `index`, keeping it when `wanted` and closer. Hit or miss is
// decided by the watertight test (Woop, Benthin & Wald 2013: no ray passes
// between triangles sharing an edge); the distance comes from the plane of
// the stable normal, since the watertight test's barycentric distance loses
// up to 1e-3 relative on needle-thin triangles. Called in subgroup-uniform
// control flow; lanes with nothing to test pass index 0.
void intersect_triangle(uint index, bool wanted) {
  // Triangle i is words [9i, 9i + 9): four aligned pairs and the word left
  // over, at the start for odd i and at the end for even i.
  const uint first = 9u * index;
  const bool odd = (first & 1u) != 0u;
  const uint pair = (first + 1u) >> 1u;
  const uvec2 p0 = triangle_pair(pair), p1 = triangle_pair(pair + 1u), p2 = triangle_pair(pair + 2u),
              p3 = triangle_pair(pair + 3u);
  const uint single = triangle_word(odd ? first : first + 8u);
  const vec3 v0 = uintBitsToFloat(odd ? uvec3(single, p0.x, p0.y) : uvec3(p0.x, p0.y, p1.x));
  const vec3 v1 = uintBitsToFloat(odd ? uvec3(p1.x, p1.y, p2.x) : uvec3(p1.y, p2.x, p2.y));
  const vec3 v2 = uintBitsToFloat(odd ? uvec3(p2.y, p3.x, p3.y) : uvec3(p3.x, p3.y, single));
  precise const vec3 a = v0 - ray_origin;
  precise const vec3 b = v1 - ray_origin;
  precise const vec3 c = v2 - ray_origin;
  precise const float ax = a[shear_kx] - shear.x * a[shear_kz], ay = a[shear_ky] - shear.y * a[shear_kz];
  precise const float bx = b[shear_kx] - shear.x * b[shear_kz], by = b[shear_ky] - shear.y * b[shear_kz];
  precise const float cx = c[shear_kx] - shear.x * c[shear_kz], cy = c[shear_ky] - shear.y * c[shear_kz];
  // Edge functions; the same products for an edge shared by two triangles,
  // so a ray through the edge hits at least one of them.
  precise const float u = cx * by - cy * bx;
  precise const float v = ax * cy - ay * cx;
  precise const float w = bx * ay - by * ax;
  const bool outside = (u < 0.0 || v < 0.0 || w < 0.0) && (u > 0.0 || v > 0.0 || w > 0.0);
  precise const float det = u + v + w;
  precise const vec3 n = stable_normal(c - a, a - b, b - c);
  precise const float t = dot(a, n) / dot(ray_dir, n);
  if (wanted && !outside && det != 0.0 && t >= ray_tmin && t < closest_t) {
    closest_t = t;
    closest_triangle = index;
  }
}

// --- Traversal state of the lane --------------------------------------------
// `node` is the entry to process next: an internal node (< kLeafFlag), a leaf
// reference, or kInvalidIndex when the stack ran dry. `leaf` is a leaf put
// aside until the whole subgroup has one (speculative traversal);
// [triangle_next, triangle_end) are the triangles of the leaf being tested.
uint node, leaf;
float node_entry;  // entry distance of `node`'s box, to cull it once closer hits exist
uint triangle_next, triangle_end;
uint stack_size;
// Entries pack a reference (low word) with its box's entry distance (high
// word): one 8-byte access per push or pop instead of two 4-byte ones.
uint64_t stack[STACK_SIZE];
bool stack_overflowed;
uint visited_nodes, tested_boxes, tested_triangles;

bool is_leaf(uint ref) { return ref >= kLeafFlag && ref != kInvalidIndex; }

void push(uint ref, float entry) {
  if (stack_size < STACK_SIZE) {
    stack[stack_size] = packUint2x32(uvec2(ref, floatBitsToUint(entry)));
    ++stack_size;
  } else {
    stack_overflowed = true;  // reported by the host as an error, never ignored
  }
}

// Pops into `node` the nearest entry that may still hold a closer hit.
void pop_next() {
  node = kInvalidIndex;
  while (stack_size > 0u) {
    --stack_size;
    const uvec2 top = unpackUint2x32(stack[stack_size]);
    if (uintBitsToFloat(top.y) <= closest_t) {
      node = top.x;
      node_entry = uintBitsToFloat(top.y);
      return;
    }
  }
}

// Children 2m and 2m + 1 of a node fill its words [2 + 14m, 16 + 14m):
// seven pairs, the header pair being pair 0.
struct ChildPair {
  vec3 lo0, hi0;
  uint ref0;
  vec3 lo1, hi1;
  uint ref1;
};

ChildPair load_child_pair(uint node_first_pair, uint m) {
  const uint p = node_first_pair + 1u + 7u * m;
  const uvec2 a = node_pair(p), b = node_pair(p + 1u), c = node_pair(p + 2u), d = node_pair(p + 3u),
              e = node_pair(p + 4u), f = node_pair(p + 5u), g = node_pair(p + 6u);
  return ChildPair(uintBitsToFloat(uvec3(a, b.x)), uintBitsToFloat(uvec3(b.y, c)), d.x,
                   uintBitsToFloat(uvec3(d.y, e)), uintBitsToFloat(uvec3(f, g.x)), g.y);
}

// Entry distance of the ray into a child's box, or kInfinity for a miss.
float box_entry(vec3 lo, vec3 hi) {
  const vec3 t0 = (lo - ray_origin) * ray_inv_dir;
  const vec3 t1 = (hi - ray_origin) * ray_inv_dir;
  const vec3 near = min(t0, t1), far = max(t0, t1);
  const float enter = max(max(near.x, near.y), max(near.z, ray_tmin));
  const float leave = min(min(far.x, far.y), far.z) * kSlabPadding;
  return enter <= min(leave, closest_t) ? enter : kInfinity;
}

#define COMPARE_EXCHANGE(i, j)                               \
  if (entry[j] < entry[i]) {                                 \
    const float te = entry[i];                               \
    entry[i] = entry[j];                                     \
    entry[j] = te;                                           \
    const uint tr = ref[i];                                  \
    ref[i] = ref[j];                                         \
    ref[j] = tr;                                             \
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

// The same for a quantized node (layout.h): its 40 to 96 bytes are read at
// once, and each plane decodes as fma(q, step, origin), the arithmetic the
// encoder checked containment in.
void open_quantized(uint node_index, out float entry[8], out uint ref[8]) {
  const uint first_pair = node_index * (kQuantizedNodeWords / 2u);
  const uvec2 h0 = node_pair(first_pair), h1 = node_pair(first_pair + 1u);
  const vec3 origin = uintBitsToFloat(uvec3(h0, h1.x));
  const vec3 grid = uintBitsToFloat((uvec3(h1.y, h1.y >> 8u, h1.y >> 16u) & 0xFFu) << 23u);
  uint boxes[12];  // sized for ARITY 8
  [[unroll]] for (uint p = 0u; p < kQuantizedBoxWords / 2u; ++p) {
    const uvec2 pair = node_pair(first_pair + 2u + p);
    boxes[2u * p] = pair.x;
    boxes[2u * p + 1u] = pair.y;
  }
  [[unroll]] for (uint p = 0u; p < ARITY / 2u; ++p) {
    const uvec2 pair = node_pair(first_pair + 2u + kQuantizedBoxWords / 2u + p);
    ref[2u * p] = pair.x;
    ref[2u * p + 1u] = pair.y;
  }
  [[unroll]] for (uint c = 0u; c < ARITY; ++c) {
    uint q[6];
    [[unroll]] for (uint i = 0u; i < 6u; ++i) {
      const uint byte_index = 6u * c + i;
      q[i] = (boxes[byte_index >> 2u] >> (8u * (byte_index & 3u))) & 0xFFu;
    }
    const vec3 lo = fma(vec3(q[0], q[1], q[2]), grid, origin), hi = fma(vec3(q[3], q[4], q[5]), grid, origin);
    entry[c] = ref[c] != 0u ? box_entry(lo, hi) : kInfinity;
  }
}

// Opens internal `node` when `wanted`: tests its children, sorts the hit ones
// near to far by an optimal sorting network, pushes all but the nearest and
// continues with it. Called in subgroup-uniform control flow; lanes that do
// not want a node read the root's children instead and discard them.
void visit_node(bool wanted) {
  // Sized for the widest node so the sorting networks index in range for
  // every specialization; only [0, ARITY) is used.
  float entry[8];
  uint ref[8];
  if (QUANTIZED)
    open_quantized(wanted ? node : 0u, entry, ref);
  else
    open_full(wanted ? node : 0u, entry, ref);
  if (!wanted) return;
  if (COUNTERS) {
    ++visited_nodes;
    [[unroll]] for (uint c = 0u; c < ARITY; ++c) tested_boxes += ref[c] != 0u ? 1u : 0u;
  }
  if (ARITY == 2u) {
    COMPARE_EXCHANGE(0, 1)
  } else if (ARITY == 4u) {
    COMPARE_EXCHANGE(0, 1) COMPARE_EXCHANGE(2, 3) COMPARE_EXCHANGE(0, 2) COMPARE_EXCHANGE(1, 3)
    COMPARE_EXCHANGE(1, 2)
  } else if (ARITY == 6u) {
    COMPARE_EXCHANGE(0, 5) COMPARE_EXCHANGE(1, 3) COMPARE_EXCHANGE(2, 4) COMPARE_EXCHANGE(1, 2)
    COMPARE_EXCHANGE(3, 4) COMPARE_EXCHANGE(0, 3) COMPARE_EXCHANGE(2, 5) COMPARE_EXCHANGE(0, 1)
    COMPARE_EXCHANGE(2, 3) COMPARE_EXCHANGE(4, 5) COMPARE_EXCHANGE(1, 2) COMPARE_EXCHANGE(3, 4)
  } else if (ARITY == 8u) {
    COMPARE_EXCHANGE(0, 2) COMPARE_EXCHANGE(1, 3) COMPARE_EXCHANGE(4, 6) COMPARE_EXCHANGE(5, 7)
    COMPARE_EXCHANGE(0, 4) COMPARE_EXCHANGE(1, 5) COMPARE_EXCHANGE(2, 6) COMPARE_EXCHANGE(3, 7)
    COMPARE_EXCHANGE(0, 1) COMPARE_EXCHANGE(2, 3) COMPARE_EXCHANGE(4, 5) COMPARE_EXCHANGE(6, 7)
    COMPARE_EXCHANGE(2, 4) COMPARE_EXCHANGE(3, 5) COMPARE_EXCHANGE(1, 4) COMPARE_EXCHANGE(3, 6)
    COMPARE_EXCHANGE(1, 2) COMPARE_EXCHANGE(3, 4) COMPARE_EXCHANGE(5, 6)
  }
  [[unroll]] for (uint c = ARITY - 1u; c > 0u; --c)
    if (entry[c] != kInfinity) push(ref[c], entry[c]);
  if (entry[0] != kInfinity) {
    node = ref[0];
    node_entry = entry[0];
  } else {
    pop_next();
  }
}

// Starts testing a leaf's triangles.
void begin_leaf(uint ref) {
  triangle_next = ref & kLeafFirstMask;
  triangle_end = triangle_next + ((ref >> kLeafCountShift) & kLeafCountMask);
  if (COUNTERS) tested_triangles += triangle_end - triangle_next;
}

// One round of speculative while-while traversal (Aila & Laine 2009) for the
// lanes with a ray. Both loops are subgroup-uniform: a lane with nothing to
// do in a loop just stays idle until the subgroup leaves it.
void traverse_round(bool has_ray) {
  // Internal nodes, until every lane still traversing has a leaf in hand. A
  // lane that meets its first leaf puts it aside and keeps traversing.
  while (true) {
    if (has_ray && node != kInvalidIndex && node_entry > closest_t) pop_next();  // culled by a closer hit
    // Counting kernels do not speculate: a lane stops at its first leaf, so
    // its counts depend on its own ray only (exact regression figures).
    const bool opening = has_ray && node < kLeafFlag && !(COUNTERS && leaf != kInvalidIndex);
    if (!subgroupAny(opening)) break;
    visit_node(opening);
    if (opening && is_leaf(node) && leaf == kInvalidIndex) {
      leaf = node;
      pop_next();
    }
    if (subgroupAll(!(has_ray && node < kLeafFlag) || leaf != kInvalidIndex)) break;
  }
  // Triangles, one per lane per iteration: the postponed leaf, then any
  // leaves that come next on the stack.
  while (true) {
    if (has_ray && triangle_next == triangle_end) {
      if (node != kInvalidIndex && node_entry > closest_t) pop_next();
      if (leaf != kInvalidIndex) {
        begin_leaf(leaf);
        leaf = kInvalidIndex;
      } else if (is_leaf(node)) {
        begin_leaf(node);
        pop_next();
      }
    }
    const bool testing = has_ray && triangle_next < triangle_end;
    if (!subgroupAny(testing)) break;
    intersect_triangle(testing ? triangle_next : 0u, testing);
    if (testing) ++triangle_next;
  }
}

#ifdef WBVH_SHADER_CLOCK
// Device clock relative to a per-launch base, so 32-bit values wrap safely.
// The first subgroup to arrive sets the base 2^30 ticks before its own
// reading (odd, so it is never the "unset" 0); every reading of the launch
// then lies within [base, base + 2^32) and subtracts without ambiguity.
uint clock_since_base(uint slot) {
  const uint now = clockRealtime2x32EXT().x;
  const uint candidate = (now - (1u << 30u)) | 1u;
  const uint base = atomicCompSwap(slots[slot].clock_base, 0u, candidate);
  return now - (base == 0u ? candidate : base);
}
#endif

// Traces every ray of launch `slot`; called by all invocations of the
// dispatch in uniform control flow.
void trace_launch(uint slot) {
  const uint ray_count = slots[slot].ray_count;
  const uint first_ray = ray_base(slot), first_hit = hit_base(slot);
  const uint lanes = subgroupBallotBitCount(subgroupBallot(true));
#ifdef WBVH_SHADER_CLOCK
  if (subgroupElect()) atomicMax(slots[slot].clock_start_inv, ~clock_since_base(slot));
#endif
  bool has_ray = false;
  uint ray_index = 0u;
  while (true) {
    // Refill: one atomicAdd for all idle lanes of the subgroup.
    const uvec4 idle = subgroupBallot(!has_ray);
    const uint idle_count = subgroupBallotBitCount(idle);
    if (lanes - idle_count < FETCH_THRESHOLD) {
      uint first = 0u;
      if (subgroupElect()) first = atomicAdd(slots[slot].next_ray, idle_count);
      first = subgroupBroadcastFirst(first);
      const uint candidate = first + subgroupBallotExclusiveBitCount(idle);
      const bool take = !has_ray && candidate < ray_count;
      const Ray r = rays[first_ray + (take ? candidate : 0u)];  // full-mask load, see the top
      if (take) {
        ray_index = candidate;
        setup_ray(r);
        node = 0u;  // the root
        node_entry = ray_tmin;
        leaf = kInvalidIndex;
        triangle_next = triangle_end = 0u;
        stack_size = 0u;
        stack_overflowed = false;
        visited_nodes = tested_boxes = tested_triangles = 0u;
        has_ray = true;
      }
    }
    if (subgroupAll(!has_ray)) break;  // nothing left to fetch or trace
    traverse_round(has_ray);
    const bool done = has_ray && node == kInvalidIndex && leaf == kInvalidIndex && triangle_next == triangle_end;
    if (done) {
      hits[first_hit + ray_index] = Hit(closest_t, closest_triangle);
      if (stack_overflowed) atomicAdd(globals.stack_overflows, 1u);
      has_ray = false;
    }
    const uvec4 finished = subgroupBallot(done);
    if (finished != uvec4(0u)) {
      uint nodes_sum = 0u, boxes_sum = 0u, triangles_sum = 0u;
      if (COUNTERS) {
        nodes_sum = subgroupAdd(done ? visited_nodes : 0u);
        boxes_sum = subgroupAdd(done ? tested_boxes : 0u);
        triangles_sum = subgroupAdd(done ? tested_triangles : 0u);
      }
      if (subgroupElect()) {
        atomicAdd(slots[slot].finished, subgroupBallotBitCount(finished));
        if (COUNTERS) {
          ADD_COUNTER(slots[slot].nodes_visited, nodes_sum)
          ADD_COUNTER(slots[slot].boxes_tested, boxes_sum)
          ADD_COUNTER(slots[slot].triangles_tested, triangles_sum)
        }
      }
    }
  }
#ifdef WBVH_SHADER_CLOCK
  if (subgroupElect()) atomicMax(slots[slot].clock_end, clock_since_base(slot));
#endif
}

#endif
