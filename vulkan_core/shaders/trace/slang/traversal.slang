// Closest-hit traversal of the wide BVH (layout.h) with speculative
// while-while loops (Aila & Laine 2009): the Slang twin of
// trace/traversal.glsl. Same algorithm, same arithmetic in the same order, so
// both kernels return the same hits for the same rays; what differs is how it
// is written: the lane's state is a struct with member functions
// (TraversalStack, Traversal) instead of GLSL globals, and the arity is a type
// (IWideNode, child_order.slang), so Traversal<Node> is instantiated for
// every arity (scheduler.slang).
//
// This module is the loop and the lane's traversal state; the parts it uses
// live one concept per module, as in GLSL: intersect.slang, nodes_full.slang
// / nodes_quantized.slang (node decoding per layout), child_order.slang;
// scheduler.slang hands it the rays. Lanes never wait on each other inside a
// loop of their own (that hangs on lockstep subgroups such as lavapipe's);
// lanes without work simply stay masked off.
__exported import nodes_full;
__exported import nodes_quantized;

// --- Traversal stack -----------------------------------------------------------
// With kStackEntryNode (the paper's) an entry is the reference alone; with
// kStackEntryNodeDistance also its box's entry distance, so farther entries
// are skipped at pop. One array of words, exactly the size the
// specialization needs (a kernel declares no stack it does not use): the
// references, then the distances as a second plane, as in traversal.glsl.
static const bool kStackDistances = STACK_ENTRY == kStackEntryNodeDistance;
struct TraversalStack {
  uint size;
  uint words[STACK_ENTRY == kStackEntryNodeDistance ? 2u * STACK_SIZE : STACK_SIZE];
  bool overflowed;  // reported by the host as an error, never ignored

  [mutating]
  void clear() {
    size = 0u;
    overflowed = false;
  }
  [mutating]
  void push(uint r, float e) {
    if (size < STACK_SIZE) {
      words[size] = r;
      if (kStackDistances) words[STACK_SIZE + size] = asuint(e);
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
  RayState ray;
  uint node, leaf;
  float node_entry;  // entry distance of `node`'s box, to cull it once closer hits exist
  uint triangle_next, triangle_end;
  TraversalStack stack;
  uint visited_nodes, tested_boxes, tested_triangles;

  // A lane without a ray yet (it still runs the subgroup-uniform loops, with
  // its results discarded). The stack's words stay uninitialized: they are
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

  // Pops into `node` the nearest entry that may still hold a closer hit (with
  // node-only entries: the top one; its children's box tests cull instead).
  [mutating]
  void pop_next() {
    node = kInvalidIndex;
    if (!kStackDistances) {
      if (stack.size > 0u) {
        --stack.size;
        node = stack.words[stack.size];
        node_entry = ray.tmin;
      }
      return;
    }
    while (stack.size > 0u) {
      --stack.size;
      // Indexed in place: a non-mutating accessor would copy the array.
      const float entry = asfloat(stack.words[STACK_SIZE + stack.size]);
      if (entry <= ray.closest_t) {
        node = stack.words[stack.size];
        node_entry = entry;
        return;
      }
    }
  }

  // Opens internal `node` when `wanted`: tests its children (decoded by the
  // node layout's module), sorts the hit ones near to far (child_order.slang),
  // pushes all but the nearest and continues with it.
  // Called in subgroup-uniform control flow; lanes that do not want a node
  // read the root's children instead and discard them, so the loads never
  // run under a divergent mask.
  [mutating]
  void visit_node(bool wanted) {
    ChildHits hits;
    const uint read = wanted ? node : 0u;
    const uint count = QUANTIZED ? open_quantized<Node>(ray, read, hits) : open_full<Node>(ray, read, hits);
    if (!wanted) return;
    if (TEST_TRAVERSAL_SPIN != 0u) {
      // Test hook, as in trace/traversal.glsl.
      uint spin = node | 1u;
      for (uint i = 0u; i < TEST_TRAVERSAL_SPIN; ++i) {
        spin ^= spin << 13;
        spin ^= spin >> 17;
        spin ^= spin << 5;
      }
      if (spin == 0u) stack.overflowed = true;
    }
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
      if (has_ray && node != kInvalidIndex && node_entry > ray.closest_t) pop_next();  // culled by a closer hit
      // Counting kernels do not speculate (see traversal.glsl).
      const bool opening =
          has_ray && node < kLeafFlag && !(COUNTERS && !TEST_COUNT_SPECULATION && leaf != kInvalidIndex);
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
        if (node != kInvalidIndex && node_entry > ray.closest_t) pop_next();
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
      if (testing) ++triangle_next;
    }
  }
}
