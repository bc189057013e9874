// Closest-hit traversal of the wide BVH (layout.h) by persistent threads with
// speculative while-while loops (Aila & Laine 2009), for any ARITY.
//
// Each lane owns one ray. The loop that fetches rays is subgroup-uniform:
// when fewer than FETCH_THRESHOLD lanes are busy, one lane takes a batch of
// ray indices with a single atomicAdd for all idle lanes. Lanes never wait on
// each other inside a loop of their own (that hangs on lockstep subgroups such
// as lavapipe's); lanes without work simply stay masked off.
#ifndef WBVH_TRACE_TRAVERSAL_GLSL
#define WBVH_TRACE_TRAVERSAL_GLSL

#include "trace/resources.glsl"

const uint kNodeWords = kWideHeaderWords + ARITY * kWideChildWords;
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

void intersect_triangle(uint index) {
  const Triangle tri = triangles[index];
  precise const vec3 a = vec3(tri.v0x, tri.v0y, tri.v0z) - ray_origin;
  precise const vec3 b = vec3(tri.v1x, tri.v1y, tri.v1z) - ray_origin;
  precise const vec3 c = vec3(tri.v2x, tri.v2y, tri.v2z) - ray_origin;
  precise const float ax = a[shear_kx] - shear.x * a[shear_kz], ay = a[shear_ky] - shear.y * a[shear_kz];
  precise const float bx = b[shear_kx] - shear.x * b[shear_kz], by = b[shear_ky] - shear.y * b[shear_kz];
  precise const float cx = c[shear_kx] - shear.x * c[shear_kz], cy = c[shear_ky] - shear.y * c[shear_kz];
  // Edge functions; the same products for an edge shared by two triangles,
  // so a ray through the edge hits at least one of them.
  precise const float u = cx * by - cy * bx;
  precise const float v = ax * cy - ay * cx;
  precise const float w = bx * ay - by * ax;
  if ((u < 0.0 || v < 0.0 || w < 0.0) && (u > 0.0 || v > 0.0 || w > 0.0)) return;
  precise const float det = u + v + w;
  if (det == 0.0) return;
  precise const float t_scaled =
      u * (shear.z * a[shear_kz]) + v * (shear.z * b[shear_kz]) + w * (shear.z * c[shear_kz]);
  precise const float t = t_scaled / det;
  if (t >= ray_tmin && t < closest_t) {
    closest_t = t;
    closest_triangle = index;
  }
}

// --- Traversal state of the lane --------------------------------------------
// `node` is the entry to process next: an internal node (< kLeafFlag), a leaf
// reference, or kInvalidIndex when the stack ran dry. `leaf` is a leaf put
// aside until the whole subgroup has one (speculative traversal).
uint node, leaf;
float node_entry;  // entry distance of `node`'s box, to cull it once closer hits exist
uint stack_size;
uint stack_ref[STACK_SIZE];
float stack_entry[STACK_SIZE];
bool stack_overflowed;
uint visited_nodes, tested_boxes, tested_triangles;

bool is_leaf(uint ref) { return ref >= kLeafFlag && ref != kInvalidIndex; }

void push(uint ref, float entry) {
  if (stack_size < STACK_SIZE) {
    stack_ref[stack_size] = ref;
    stack_entry[stack_size] = entry;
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
    if (stack_entry[stack_size] <= closest_t) {
      node = stack_ref[stack_size];
      node_entry = stack_entry[stack_size];
      return;
    }
  }
}

float child_word(uint word) { return uintBitsToFloat(nodes[word]); }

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

// Tests the children of internal `node`, sorts the hit ones near to far by an
// optimal sorting network, pushes all but the nearest, continues with it.
void visit_node() {
  const uint base = node * kNodeWords;
  const uint count = nodes[base];
  // Sized for the widest node so the sorting networks index in range for
  // every specialization; only [0, ARITY) is used.
  float entry[8];
  uint ref[8];
  // The next child's box is loaded while the current one is tested.
  uint word = base + kWideHeaderWords;
  vec3 next_lo = vec3(child_word(word), child_word(word + 1u), child_word(word + 2u));
  vec3 next_hi = vec3(child_word(word + 3u), child_word(word + 4u), child_word(word + 5u));
  uint next_ref = nodes[word + 6u];
  [[unroll]] for (uint c = 0u; c < ARITY; ++c) {
    const vec3 lo = next_lo, hi = next_hi;
    ref[c] = next_ref;
    word += kWideChildWords;
    if (c + 1u < count) {
      next_lo = vec3(child_word(word), child_word(word + 1u), child_word(word + 2u));
      next_hi = vec3(child_word(word + 3u), child_word(word + 4u), child_word(word + 5u));
      next_ref = nodes[word + 6u];
    }
    entry[c] = c < count ? box_entry(lo, hi) : kInfinity;
  }
  if (COUNTERS) {
    ++visited_nodes;
    tested_boxes += count;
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

void intersect_leaf(uint ref) {
  const uint first = ref & kLeafFirstMask;
  const uint count = (ref >> kLeafCountShift) & kLeafCountMask;
  for (uint i = 0u; i < count; ++i) intersect_triangle(first + i);
  if (COUNTERS) tested_triangles += count;
}

// One round of while-while traversal for a lane with a ray.
void traverse_round() {
  // Internal nodes until every lane still here holds a leaf.
  while (node < kLeafFlag) {
    visit_node();
    if (is_leaf(node) && leaf == kInvalidIndex) {
      leaf = node;
      pop_next();
    }
    if (subgroupAll(leaf != kInvalidIndex)) break;
  }
  // Leaves: the postponed one, then any that follow on the stack.
  while (leaf != kInvalidIndex || is_leaf(node)) {
    if (leaf == kInvalidIndex) {
      leaf = node;
      pop_next();
    }
    intersect_leaf(leaf);
    leaf = kInvalidIndex;
    if (node != kInvalidIndex && node_entry > closest_t) pop_next();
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

// Traces every ray of launch `slot`; called by all invocations of the dispatch.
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
    const uvec4 idle = subgroupBallot(!has_ray);
    const uint idle_count = subgroupBallotBitCount(idle);
    if (lanes - idle_count < FETCH_THRESHOLD) {
      uint first = 0u;
      if (subgroupElect()) first = atomicAdd(slots[slot].next_ray, idle_count);
      first = subgroupBroadcastFirst(first);
      if (!has_ray) {
        ray_index = first + subgroupBallotExclusiveBitCount(idle);
        if (ray_index < ray_count) {
          setup_ray(rays[first_ray + ray_index]);
          node = 0u;  // the root
          node_entry = ray_tmin;
          leaf = kInvalidIndex;
          stack_size = 0u;
          stack_overflowed = false;
          visited_nodes = tested_boxes = tested_triangles = 0u;
          has_ray = true;
        }
      }
    }
    if (subgroupAll(!has_ray)) break;  // nothing left to fetch or trace
    if (has_ray) traverse_round();
    const bool done = has_ray && node == kInvalidIndex && leaf == kInvalidIndex;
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
