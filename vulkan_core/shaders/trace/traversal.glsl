// Closest-hit traversal of the wide BVH (layout.h) by persistent threads with
// speculative while-while loops (Aila & Laine 2009), for any ARITY.
//
// This file is the loop and the lane's traversal state; the parts it uses live
// one concept per file: intersect.glsl (ray-box and ray-triangle tests),
// nodes_full.glsl / nodes_quantized.glsl (node decoding per layout),
// child_order.glsl (sorting networks); scheduler.glsl hands it the rays.
//
// Lanes never wait on each other inside a loop of their own (that hangs on
// lockstep subgroups such as lavapipe's). Every loop that reads the BVH is
// subgroup-uniform and lanes without work read harmless data (the root,
// triangle 0) and discard it: a load under a divergent mask costs CPU drivers
// a mispredicted branch per lane, a full-mask load does not (about 15% less
// CPU time on lavapipe).
#ifndef WBVH_TRACE_TRAVERSAL_GLSL
#define WBVH_TRACE_TRAVERSAL_GLSL

#include "trace/child_order.glsl"
#include "trace/intersect.glsl"
#include "trace/nodes_full.glsl"
#include "trace/nodes_quantized.glsl"

// --- Traversal state of the lane --------------------------------------------
// `node` is the entry to process next: an internal node (< kLeafFlag), a leaf
// reference, or kInvalidIndex when the stack ran dry. `leaf` is a leaf put
// aside until the whole subgroup has one (speculative traversal);
// [triangle_next, triangle_end) are the triangles of the leaf being tested.
uint node, leaf;
float node_entry;  // entry distance of `node`'s box, to cull it once closer hits exist
uint triangle_next, triangle_end;
uint stack_size;
// With kStackEntryNode (the paper's) an entry is the reference alone; with
// kStackEntryNodeDistance also its box's entry distance, so farther entries
// are skipped at pop. One array of words, exactly the size the
// specialization needs (a kernel declares no stack it does not use): the
// references, then the distances as a second plane, as the Slang twin
// (slang/traversal.slang) and the shared stack lay it out.
const bool kStackDistances = STACK_ENTRY == kStackEntryNodeDistance;
// Where the entries live: the lane's own array, unless a variant's file
// included before this one defines the stack_* accessors over other memory
// (traversal_shared_stack.glsl).
#ifndef WBVH_TRACE_STACK_STORAGE
uint stack_words[STACK_ENTRY == kStackEntryNodeDistance ? 2u * STACK_SIZE : STACK_SIZE];
void stack_store_ref(uint i, uint ref) { stack_words[i] = ref; }
uint stack_load_ref(uint i) { return stack_words[i]; }
void stack_store_distance(uint i, float entry) { stack_words[STACK_SIZE + i] = floatBitsToUint(entry); }
float stack_load_distance(uint i) { return uintBitsToFloat(stack_words[STACK_SIZE + i]); }
#endif
bool stack_overflowed;
uint visited_nodes, tested_boxes, tested_triangles;

// Starts the lane on ray `r` at the root.
void start_traversal(Ray r) {
  setup_ray(r);
  node = 0u;  // the root
  node_entry = ray_tmin;
  leaf = kInvalidIndex;
  triangle_next = triangle_end = 0u;
  stack_size = 0u;
  stack_overflowed = false;
  visited_nodes = tested_boxes = tested_triangles = 0u;
}

bool traversal_finished() { return node == kInvalidIndex && leaf == kInvalidIndex && triangle_next == triangle_end; }

bool is_leaf(uint ref) { return ref >= kLeafFlag && ref != kInvalidIndex; }

void push(uint ref, float entry) {
  if (stack_size < STACK_SIZE) {
    stack_store_ref(stack_size, ref);
    if (kStackDistances) stack_store_distance(stack_size, entry);
    ++stack_size;
  } else {
    stack_overflowed = true;  // reported by the host as an error, never ignored
  }
}

// Pops into `node` the nearest entry that may still hold a closer hit (with
// node-only entries: the top one; its children's box tests cull instead).
void pop_next() {
  node = kInvalidIndex;
  if (!kStackDistances) {
    if (stack_size > 0u) {
      --stack_size;
      node = stack_load_ref(stack_size);
      node_entry = ray_tmin;
    }
    return;
  }
  while (stack_size > 0u) {
    --stack_size;
    const float entry = stack_load_distance(stack_size);
    if (entry <= closest_t) {
      node = stack_load_ref(stack_size);
      node_entry = entry;
      return;
    }
  }
}

// Opens internal `node` when `wanted`: tests its children (decoded by the
// node layout's file), sorts the hit ones near to far (child_order.glsl),
// pushes all but the nearest and continues with it. Called in subgroup-uniform control flow; lanes that do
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
  if (TEST_TRAVERSAL_SPIN != 0u) {
    // Test hook: a slower traversal on purpose. xorshift keeps a non-zero
    // word non-zero, so the branch that keeps the loop alive never runs.
    uint spin = node | 1u;
    for (uint i = 0u; i < TEST_TRAVERSAL_SPIN; ++i) {
      spin ^= spin << 13;
      spin ^= spin >> 17;
      spin ^= spin << 5;
    }
    if (spin == 0u) stack_overflowed = true;
  }
  if (COUNTERS) {
    ++visited_nodes;
    [[unroll]] for (uint c = 0u; c < ARITY; ++c) tested_boxes += ref[c] != 0u ? 1u : 0u;
  }
  SORT_CHILDREN_NEAR_TO_FAR()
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
    // its counts depend on its own ray only (exact regression figures);
    // TEST_COUNT_SPECULATION counts the timed kernels' speculation instead.
    const bool opening =
        has_ray && node < kLeafFlag && !(COUNTERS && !TEST_COUNT_SPECULATION && leaf != kInvalidIndex);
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

#endif
