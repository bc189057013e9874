// Closest-hit traversal of the wide BVH (layout.h) by persistent threads with
// speculative while-while loops (Aila & Laine 2009): the Slang twin of
// trace/traversal.glsl. Same algorithm, same arithmetic in the same order, so
// both kernels return the same hits for the same rays; what differs is how it
// is written:
//   - the arity is a type (IWideNode: child count and sorting network), and
//     the lane's traversal a generic Traversal<Node> (trace_launch<Node,
//     Clock>) instantiated for every arity; the ARITY specialization
//     constant picks the instantiation when the pipeline is created
//     (trace_launch_any_arity), so the loops over children unroll with
//     compile-time bounds;
//   - the lane's state is a struct with member functions (RayState,
//     TraversalStack, Traversal) instead of GLSL globals;
//   - the shader clock is a type too (IShaderClock: NoClock, DeviceClock),
//     so traverse.slang and traverse_clock.slang differ in one type argument.
//
// Each lane owns one ray. The loop that fetches rays is subgroup-uniform:
// when fewer than FETCH_THRESHOLD lanes are busy, one lane takes a batch of
// ray indices with a single atomic add for all idle lanes. Lanes never wait on
// each other inside a loop of their own (that hangs on lockstep subgroups such
// as lavapipe's); lanes without work simply stay masked off.
__exported import resources;

// Ize 2013, "Robust BVH Ray Traversal": scaling the exit distance by
// 1 + 2 * gamma(3) makes the slab test conservative under rounding.
static const float kSlabPadding = 1.0000003576f;
// Direction components below this are replaced by it (keeping the sign), so
// the reciprocal stays finite and a slab never computes 0 * inf = NaN.
static const float kTinyDirection = 1e-30f;

// --- Exact float arithmetic --------------------------------------------------
// GLSL's `precise`: the driver must not fuse (or reorder) these operations,
// so rays through an edge shared by two triangles hit at least one of them
// (watertightness) and the results match the GLSL kernel bit for bit.
// Slang 2026.12 drops both `precise` and fp-mode precise on SPIR-V (no
// NoContraction is emitted, and the optimizer may reassociate; Slang issues
// #11933 and #12198), so these emit the decorated instruction themselves.
[ForceInline]
float exact_add(float a, float b) {
  return spirv_asm {
    %r:$$float = OpFAdd $a $b;
    OpDecorate %r NoContraction;
    result:$$float = OpCopyObject %r;
  };
}
[ForceInline]
float exact_sub(float a, float b) {
  return spirv_asm {
    %r:$$float = OpFSub $a $b;
    OpDecorate %r NoContraction;
    result:$$float = OpCopyObject %r;
  };
}
[ForceInline]
float exact_mul(float a, float b) {
  return spirv_asm {
    %r:$$float = OpFMul $a $b;
    OpDecorate %r NoContraction;
    result:$$float = OpCopyObject %r;
  };
}
[ForceInline]
float3 exact_sub(float3 a, float3 b) {
  return spirv_asm {
    %r:$$float3 = OpFSub $a $b;
    OpDecorate %r NoContraction;
    result:$$float3 = OpCopyObject %r;
  };
}
[ForceInline]
float3 exact_mul(float3 a, float3 b) {
  return spirv_asm {
    %r:$$float3 = OpFMul $a $b;
    OpDecorate %r NoContraction;
    result:$$float3 = OpCopyObject %r;
  };
}
// OpDot as GLSL's precise dot(): the driver expands it in its own order, the
// same for both kernels.
[ForceInline]
float exact_dot(float3 a, float3 b) {
  return spirv_asm {
    %r:$$float = OpDot $a $b;
    OpDecorate %r NoContraction;
    result:$$float = OpCopyObject %r;
  };
}

// Normal of the triangle with edges e0 = v2 - v0, e1 = v0 - v1, e2 = v1 - v2
// whose components come from whichever of e0 x e1, e1 x e2 cancels less (as
// Embree's robust mode does): accurate for slivers, where one fixed pair of
// nearly parallel edges loses most digits.
float3 stable_normal(float3 e0, float3 e1, float3 e2) {
  const float3 p01 = exact_mul(e0.zxy, e1.yzx);
  const float3 p12 = exact_mul(e1.zxy, e2.yzx);
  const float3 n01 = exact_sub(exact_mul(e0.yzx, e1.zxy), p01);
  const float3 n12 = exact_sub(exact_mul(e1.yzx, e2.zxy), p12);
  return select(abs(p01) < abs(p12), n01, n12);
}

// --- The lane's ray -------------------------------------------------------
struct RayState {
  float3 origin, dir, inv_dir;
  float tmin;
  float closest_t;        // the ray's tmax until something is hit
  uint closest_triangle;  // kInvalidIndex: no hit (yet)
  // Watertight test (Woop, Benthin & Wald 2013): the axis of the largest
  // direction component becomes z, the others are sheared onto it.
  uint kx, ky, kz;
  float3 shear;

  __init(Ray r) {
    origin = float3(r.ox, r.oy, r.oz);
    dir = float3(r.dx, r.dy, r.dz);
    tmin = r.tmin;
    closest_t = r.tmax;
    closest_triangle = kInvalidIndex;
    const float3 tiny = select(dir < float3(0.0f), float3(-kTinyDirection), float3(kTinyDirection));
    const float3 safe = select(abs(dir) < float3(kTinyDirection), tiny, dir);
    inv_dir = 1.0f / safe;
    const float3 a = abs(dir);
    kz = a.x > a.y ? (a.x > a.z ? 0u : 2u) : (a.y > a.z ? 1u : 2u);
    kx = kz == 2u ? 0u : kz + 1u;
    ky = kx == 2u ? 0u : kx + 1u;
    if (dir[kz] < 0.0f) {  // keep the winding: swap the other two axes
      const uint k = kx;
      kx = ky;
      ky = k;
    }
    shear = float3(dir[kx] / dir[kz], dir[ky] / dir[kz], 1.0f / dir[kz]);
  }

  // Entry distance of the ray into a box, or kInfinity for a miss (or a box
  // behind the closest hit so far).
  float box_entry(float3 lo, float3 hi) {
    const float3 t0 = (lo - origin) * inv_dir;
    const float3 t1 = (hi - origin) * inv_dir;
    const float3 near = min(t0, t1), far = max(t0, t1);
    const float enter = max(max(near.x, near.y), max(near.z, tmin));
    const float leave = min(min(far.x, far.y), far.z) * kSlabPadding;
    return enter <= min(leave, closest_t) ? enter : kInfinity;
  }

  // Tests triangle `index`, keeping it when `wanted` and closer. Hit or miss
  // is decided by the watertight test (Woop, Benthin & Wald 2013: no ray
  // passes between triangles sharing an edge); the distance comes from the
  // plane of the stable normal, since the watertight test's barycentric
  // distance loses up to 1e-3 relative on needle-thin triangles. Called in
  // subgroup-uniform control flow: every lane loads (lanes with nothing to
  // test pass index 0), so the load never runs under a divergent execution
  // mask, which CPU drivers turn into a branch per lane.
  [mutating]
  void intersect(uint index, bool wanted) {
    const Triangle tri = WideBvh.triangle(index);
    const float3 a = exact_sub(float3(tri.v0x, tri.v0y, tri.v0z), origin);
    const float3 b = exact_sub(float3(tri.v1x, tri.v1y, tri.v1z), origin);
    const float3 c = exact_sub(float3(tri.v2x, tri.v2y, tri.v2z), origin);
    const float ax = exact_sub(a[kx], exact_mul(shear.x, a[kz])), ay = exact_sub(a[ky], exact_mul(shear.y, a[kz]));
    const float bx = exact_sub(b[kx], exact_mul(shear.x, b[kz])), by = exact_sub(b[ky], exact_mul(shear.y, b[kz]));
    const float cx = exact_sub(c[kx], exact_mul(shear.x, c[kz])), cy = exact_sub(c[ky], exact_mul(shear.y, c[kz]));
    // Edge functions; the same products for an edge shared by two triangles,
    // so a ray through the edge hits at least one of them.
    const float u = exact_sub(exact_mul(cx, by), exact_mul(cy, bx));
    const float v = exact_sub(exact_mul(ax, cy), exact_mul(ay, cx));
    const float w = exact_sub(exact_mul(bx, ay), exact_mul(by, ax));
    const bool outside = (u < 0.0f || v < 0.0f || w < 0.0f) && (u > 0.0f || v > 0.0f || w > 0.0f);
    const float det = exact_add(exact_add(u, v), w);
    const float3 n = stable_normal(exact_sub(c, a), exact_sub(a, b), exact_sub(b, c));
    const float t = exact_dot(a, n) / exact_dot(dir, n);
    if (wanted && !outside && det != 0.0f && t >= tmin && t < closest_t) {
      closest_t = t;
      closest_triangle = index;
    }
  }
}

// --- Node arity as a type ----------------------------------------------------
// The children of one node after the box tests: entry distances (kInfinity
// for a miss) and references. Sized for the widest node so one type serves
// every arity; only [0, Node.kChildren) is used.
struct ChildHits {
  float entry[8];
  uint ref[8];

  [mutating]
  void compare_exchange(int i, int j) {
    if (entry[j] < entry[i]) {
      const float te = entry[i];
      entry[i] = entry[j];
      entry[j] = te;
      const uint tr = ref[i];
      ref[i] = ref[j];
      ref[j] = tr;
    }
  }
}

// A wide node of one arity: how many children it has and the optimal sorting
// network that orders them near to far.
interface IWideNode {
  static const uint kChildren;
  static void sort(inout ChildHits hits);
}

struct WideNode2 : IWideNode {
  static const uint kChildren = 2;
  static void sort(inout ChildHits h) { h.compare_exchange(0, 1); }
}

struct WideNode4 : IWideNode {
  static const uint kChildren = 4;
  static void sort(inout ChildHits h) {
    h.compare_exchange(0, 1); h.compare_exchange(2, 3); h.compare_exchange(0, 2); h.compare_exchange(1, 3);
    h.compare_exchange(1, 2);
  }
}

struct WideNode6 : IWideNode {
  static const uint kChildren = 6;
  static void sort(inout ChildHits h) {
    h.compare_exchange(0, 5); h.compare_exchange(1, 3); h.compare_exchange(2, 4); h.compare_exchange(1, 2);
    h.compare_exchange(3, 4); h.compare_exchange(0, 3); h.compare_exchange(2, 5); h.compare_exchange(0, 1);
    h.compare_exchange(2, 3); h.compare_exchange(4, 5); h.compare_exchange(1, 2); h.compare_exchange(3, 4);
  }
}

struct WideNode8 : IWideNode {
  static const uint kChildren = 8;
  static void sort(inout ChildHits h) {
    h.compare_exchange(0, 2); h.compare_exchange(1, 3); h.compare_exchange(4, 6); h.compare_exchange(5, 7);
    h.compare_exchange(0, 4); h.compare_exchange(1, 5); h.compare_exchange(2, 6); h.compare_exchange(3, 7);
    h.compare_exchange(0, 1); h.compare_exchange(2, 3); h.compare_exchange(4, 5); h.compare_exchange(6, 7);
    h.compare_exchange(2, 4); h.compare_exchange(3, 5); h.compare_exchange(1, 4); h.compare_exchange(3, 6);
    h.compare_exchange(1, 2); h.compare_exchange(3, 4); h.compare_exchange(5, 6);
  }
}

// --- Shader clock as a type ----------------------------------------------------
// Readings of the launch's first start and last end (TraceSlot.clock_*).
interface IShaderClock {
  static void launch_started(uint slot);
  static void launch_ended(uint slot);
}

struct NoClock : IShaderClock {
  static void launch_started(uint slot) {}
  static void launch_ended(uint slot) {}
}

// VK_KHR_shader_clock, device scope (OpReadClockKHR Device, as GLSL's
// clockRealtime2x32EXT). Only traverse_clock.slang uses it, so only that
// module declares the capability.
struct DeviceClock : IShaderClock {
  // Device clock relative to a per-launch base, so 32-bit values wrap safely.
  // The first subgroup to arrive sets the base 2^30 ticks before its own
  // reading (odd, so it is never the "unset" 0); every reading of the launch
  // then lies within [base, base + 2^32) and subtracts without ambiguity.
  static uint since_base(uint slot) {
    const uint now = getRealtimeClock().x;
    const uint candidate = (now - (1u << 30u)) | 1u;
    const uint base = TraceState.atomic_compare_swap(TraceState.slot_word(slot, TraceState.kClockBase), 0u, candidate);
    return now - (base == 0u ? candidate : base);
  }
  static void launch_started(uint slot) {
    if (WaveIsFirstLane()) TraceState.atomic_max(TraceState.slot_word(slot, TraceState.kClockStartInv), ~since_base(slot));
  }
  static void launch_ended(uint slot) {
    if (WaveIsFirstLane()) TraceState.atomic_max(TraceState.slot_word(slot, TraceState.kClockEnd), since_base(slot));
  }
}

// --- Traversal stack -----------------------------------------------------------
struct TraversalStack {
  uint size;
  uint ref[STACK_SIZE];
  float entry[STACK_SIZE];
  bool overflowed;  // reported by the host as an error, never ignored

  [mutating]
  void clear() {
    size = 0u;
    overflowed = false;
  }
  [mutating]
  void push(uint r, float e) {
    if (size < STACK_SIZE) {
      ref[size] = r;
      entry[size] = e;
      ++size;
    } else {
      overflowed = true;
    }
  }
}

bool is_leaf(uint ref) { return ref >= kLeafFlag && ref != kInvalidIndex; }

// --- Traversal of one lane -----------------------------------------------------
// `node` is the entry to process next: an internal node (< kLeafFlag), a leaf
// reference, or kInvalidIndex when the stack ran dry. `leaf` is a leaf put
// aside until the whole subgroup has one (speculative traversal);
// [triangle_next, triangle_end) are the triangles of the leaf being tested.
struct Traversal<Node : IWideNode> {
  static const uint kNodeWords = kWideHeaderWords + Node.kChildren * kWideChildWords;
  static const uint kQuantizedBoxWords = (3u * Node.kChildren + 3u) / 4u * 2u;  // quantized_box_words
  static const uint kQuantizedNodeWords = kQuantizedHeaderWords + kQuantizedBoxWords + Node.kChildren;

  RayState ray;
  uint node, leaf;
  float node_entry;  // entry distance of `node`'s box, to cull it once closer hits exist
  uint triangle_next, triangle_end;
  TraversalStack stack;
  uint visited_nodes, tested_boxes, tested_triangles;

  // A lane without a ray yet (it still runs the subgroup-uniform loops, with
  // its results discarded). The stack's arrays stay uninitialized: they are
  // written before they are read.
  __init() {
    ray = RayState({0.0f, 0.0f, 0.0f, 0.0f, 0.0f, 0.0f, 1.0f, 0.0f});
    node = leaf = kInvalidIndex;
    node_entry = 0.0f;
    triangle_next = triangle_end = 0u;
    stack.clear();
    visited_nodes = tested_boxes = tested_triangles = 0u;
  }

  [mutating]
  void start(Ray r) {
    ray = RayState(r);
    node = 0u;  // the root
    node_entry = ray.tmin;
    leaf = kInvalidIndex;
    triangle_next = triangle_end = 0u;
    stack.clear();
    visited_nodes = tested_boxes = tested_triangles = 0u;
  }

  bool finished() { return node == kInvalidIndex && leaf == kInvalidIndex && triangle_next == triangle_end; }

  // Pops into `node` the nearest entry that may still hold a closer hit.
  [mutating]
  void pop_next() {
    node = kInvalidIndex;
    while (stack.size > 0u) {
      --stack.size;
      if (stack.entry[stack.size] <= ray.closest_t) {
        node = stack.ref[stack.size];
        node_entry = stack.entry[stack.size];
        return;
      }
    }
  }

  static float3 child_lo(uint word) {
    return float3(WideBvh.float_word(word), WideBvh.float_word(word + 1u), WideBvh.float_word(word + 2u));
  }
  static float3 child_hi(uint word) {
    return float3(WideBvh.float_word(word + 3u), WideBvh.float_word(word + 4u), WideBvh.float_word(word + 5u));
  }

  // Entry distances and references of the children of full node `index`;
  // returns the child count. Each child's box is loaded in the iteration
  // before it is tested (every node has kChildren slots, unused ones zero, so
  // the load is in range).
  uint open_full(uint index, inout ChildHits hits) {
    const uint base = index * kNodeWords;
    const uint count = WideBvh.word(base);
    uint word = base + kWideHeaderWords;
    float3 next_lo = child_lo(word), next_hi = child_hi(word);
    uint next_ref = WideBvh.word(word + 6u);
    [ForceUnroll]
    for (uint c = 0u; c < Node.kChildren; ++c) {
      const float3 lo = next_lo, hi = next_hi;
      hits.ref[c] = next_ref;
      if (c + 1u < Node.kChildren) {
        word += kWideChildWords;
        next_lo = child_lo(word);
        next_hi = child_hi(word);
        next_ref = WideBvh.word(word + 6u);
      }
      const float e = ray.box_entry(lo, hi);
      hits.entry[c] = c < count ? e : kInfinity;
    }
    return count;
  }

  // The same for a quantized node (layout.h): each plane decodes as
  // fma(q, grid, origin), the arithmetic the encoder checked containment in.
  uint open_quantized(uint index, inout ChildHits hits) {
    const uint base = index * kQuantizedNodeWords;
    const float3 origin = float3(WideBvh.float_word(base), WideBvh.float_word(base + 1u), WideBvh.float_word(base + 2u));
    const uint header = WideBvh.word(base + 3u);
    const float3 grid = asfloat((uint3(header, header >> 8u, header >> 16u) & 0xFFu) << 23u);
    const uint count = header >> 24u;
    uint boxes[12];  // sized for 8 children
    [ForceUnroll]
    for (uint w = 0u; w < kQuantizedBoxWords; ++w) boxes[w] = WideBvh.word(base + kQuantizedHeaderWords + w);
    [ForceUnroll]
    for (uint c = 0u; c < Node.kChildren; ++c) {
      uint q[6];
      [ForceUnroll]
      for (uint i = 0u; i < 6u; ++i) {
        const uint byte_index = 6u * c + i;
        q[i] = (boxes[byte_index >> 2u] >> (8u * (byte_index & 3u))) & 0xFFu;
      }
      hits.ref[c] = WideBvh.word(base + kQuantizedHeaderWords + kQuantizedBoxWords + c);
      const float3 lo = fma(float3(q[0], q[1], q[2]), grid, origin), hi = fma(float3(q[3], q[4], q[5]), grid, origin);
      const float e = ray.box_entry(lo, hi);
      hits.entry[c] = c < count ? e : kInfinity;
    }
    return count;
  }

  // Opens internal `node` when `wanted`: tests its children, sorts the hit
  // ones near to far, pushes all but the nearest and continues with it.
  // Called in subgroup-uniform control flow; lanes that do not want a node
  // read the root's children instead and discard them, so the loads never
  // run under a divergent mask.
  [mutating]
  void visit_node(bool wanted) {
    ChildHits hits;
    const uint read = wanted ? node : 0u;
    const uint count = QUANTIZED ? open_quantized(read, hits) : open_full(read, hits);
    if (!wanted) return;
    if (COUNTERS) {
      ++visited_nodes;
      tested_boxes += count;
    }
    Node.sort(hits);
    [ForceUnroll]
    for (uint c = Node.kChildren - 1u; c > 0u; --c)
      if (hits.entry[c] != kInfinity) stack.push(hits.ref[c], hits.entry[c]);
    if (hits.entry[0] != kInfinity) {
      node = hits.ref[0];
      node_entry = hits.entry[0];
    } else {
      pop_next();
    }
  }

  // Starts testing a leaf's triangles.
  [mutating]
  void begin_leaf(uint ref) {
    triangle_next = ref & kLeafFirstMask;
    triangle_end = triangle_next + ((ref >> kLeafCountShift) & kLeafCountMask);
    if (COUNTERS) tested_triangles += triangle_end - triangle_next;
  }

  // One round of speculative while-while traversal (Aila & Laine 2009) for
  // the lanes with a ray. Both loops are subgroup-uniform: a lane with
  // nothing to do in a loop just stays idle until the subgroup leaves it.
  [mutating]
  void round(bool has_ray) {
    // Internal nodes, until every lane still traversing has a leaf in hand.
    // A lane that meets its first leaf puts it aside and keeps traversing.
    while (true) {
      // Counting kernels do not speculate (see traversal.glsl).
      const bool opening = has_ray && node < kLeafFlag && !(COUNTERS && leaf != kInvalidIndex);
      if (!WaveActiveAnyTrue(opening)) break;
      visit_node(opening);
      if (opening && is_leaf(node) && leaf == kInvalidIndex) {
        leaf = node;
        pop_next();
      }
      if (WaveActiveAllTrue(!(has_ray && node < kLeafFlag) || leaf != kInvalidIndex)) break;
    }
    // Triangles, one per lane per iteration: the postponed leaf, then any
    // leaves that come next on the stack.
    while (true) {
      if (has_ray && triangle_next == triangle_end) {
        if (leaf != kInvalidIndex) {
          begin_leaf(leaf);
          leaf = kInvalidIndex;
        } else if (is_leaf(node)) {
          begin_leaf(node);
          pop_next();
        }
      }
      const bool testing = has_ray && triangle_next < triangle_end;
      if (!WaveActiveAnyTrue(testing)) break;
      ray.intersect(testing ? triangle_next : 0u, testing);
      if (testing) {
        ++triangle_next;
        if (node != kInvalidIndex && node_entry > ray.closest_t) pop_next();
      }
    }
  }
}

// Traces every ray of launch `slot`; called by all invocations of the
// dispatch in uniform control flow.
void trace_launch<Node : IWideNode, Clock : IShaderClock>(uint slot) {
  const uint ray_count = TraceState.load(TraceState.slot_word(slot, TraceState.kRayCount));
  const uint first_ray = ray_base(slot), first_hit = hit_base(slot);
  const uint lanes = WaveActiveCountBits(true);
  Clock.launch_started(slot);
  Traversal<Node> lane = Traversal<Node>();
  bool has_ray = false;
  uint ray_index = 0u;
  while (true) {
    // Refill: one atomic add for all idle lanes of the subgroup.
    const uint idle_count = WaveActiveCountBits(!has_ray);
    if (lanes - idle_count < FETCH_THRESHOLD) {
      uint first = 0u;
      if (WaveIsFirstLane()) first = TraceState.atomic_add(TraceState.slot_word(slot, TraceState.kNextRay), idle_count);
      first = WaveReadLaneFirst(first);
      const uint candidate = first + WavePrefixCountBits(!has_ray);
      const bool take = !has_ray && candidate < ray_count;
      const Ray r = rays[first_ray + (take ? candidate : 0u)];
      if (take) {
        ray_index = candidate;
        lane.start(r);
        has_ray = true;
      }
    }
    if (WaveActiveAllTrue(!has_ray)) break;  // nothing left to fetch or trace
    lane.round(has_ray);
    const bool done = has_ray && lane.finished();
    if (done) {
      hits[first_hit + ray_index] = { lane.ray.closest_t, lane.ray.closest_triangle };
      if (lane.stack.overflowed) TraceState.atomic_add(TraceState.kStackOverflows, 1u);
      has_ray = false;
    }
    const uint finished_count = WaveActiveCountBits(done);
    if (finished_count != 0u) {
      uint nodes_sum = 0u, boxes_sum = 0u, triangles_sum = 0u;
      if (COUNTERS) {
        nodes_sum = WaveActiveSum(done ? lane.visited_nodes : 0u);
        boxes_sum = WaveActiveSum(done ? lane.tested_boxes : 0u);
        triangles_sum = WaveActiveSum(done ? lane.tested_triangles : 0u);
      }
      if (WaveIsFirstLane()) {
        TraceState.atomic_add(TraceState.slot_word(slot, TraceState.kFinished), finished_count);
        if (COUNTERS) {
          TraceState.add_counter64(TraceState.slot_word(slot, TraceState.kNodesVisited), nodes_sum);
          TraceState.add_counter64(TraceState.slot_word(slot, TraceState.kBoxesTested), boxes_sum);
          TraceState.add_counter64(TraceState.slot_word(slot, TraceState.kTrianglesTested), triangles_sum);
        }
      }
    }
  }
  Clock.launch_ended(slot);
}

// The ARITY specialization constant selects the instantiation; the driver
// folds the switch when it specializes the pipeline. Other arities trace
// nothing (the host accepts only 2, 4, 6 and 8).
void trace_launch_any_arity<Clock : IShaderClock>(uint slot) {
  switch (ARITY) {
    case 2: trace_launch<WideNode2, Clock>(slot); break;
    case 4: trace_launch<WideNode4, Clock>(slot); break;
    case 6: trace_launch<WideNode6, Clock>(slot); break;
    case 8: trace_launch<WideNode8, Clock>(slot); break;
    default: break;
  }
}
