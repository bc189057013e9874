// Closest-hit traversal of the compressed wide BVH (CWBVH, layout.h) after
// Ylitie, Karras & Laine 2017, Algorithm 1: the lane's state is a node group
// (the child base of the node last opened, the hit mask of its internal
// children in bits 24..31 and its imask in bits 0..7) and a triangle group
// (a triangle base and a 24-bit hit mask). The children were put in slots
// by octant at build time, so XOR-ing a slot with the ray's octant inverse
// gives the hit mask near-to-far order: the highest set bit is the next
// child. No sorting network and one stack entry per node group, not per
// child. The cwbvh variant's kernels (src/params/variants.json) include it in
// place of traversal.glsl, with the same interface to scheduler.glsl.
//
// Loops are subgroup-uniform and lanes without work read the root and
// triangle 0, as traversal.glsl explains.
#ifndef WBVH_TRACE_CWBVH_TRAVERSAL_GLSL
#define WBVH_TRACE_CWBVH_TRAVERSAL_GLSL

#include "trace/intersect.glsl"

// --- Traversal state of the lane --------------------------------------------
// Stack entries are groups of either kind: a node group's mask has a bit in
// kCwbvhNodeHitMask, a triangle group's only in kCwbvhTriangleHitMask, and
// no empty group is ever pushed. The lane has finished when both groups in
// hand are empty (the stack is then empty too: see settle).
uvec2 node_group, triangle_group;
uint octant_inverse;  // 7 - the ray's octant (bit a: direction axis a negative), as the encoder's slots
uint64_t stack_groups[STACK_SIZE];
uint stack_size;
bool stack_overflowed;
uint visited_nodes, tested_boxes, tested_triangles;

void start_traversal(Ray r) {
  setup_ray(r);
  // The root as the only internal child of a node group with child base 0.
  node_group = uvec2(0u, 1u << kCwbvhNodeHitShift);
  triangle_group = uvec2(0u);
  const uvec3 negative = uvec3(lessThan(ray_dir, vec3(0.0)));
  octant_inverse = 7u - (negative.x | (negative.y << 1u) | (negative.z << 2u));
  stack_size = 0u;
  stack_overflowed = false;
  visited_nodes = tested_boxes = tested_triangles = 0u;
}

bool has_node_hits() { return (node_group.y & kCwbvhNodeHitMask) != 0u; }

bool traversal_finished() { return !has_node_hits() && triangle_group.y == 0u; }

void push(uvec2 group) {
  if (stack_size < STACK_SIZE) {
    stack_groups[stack_size] = packUint2x32(group);
    ++stack_size;
  } else {
    stack_overflowed = true;  // reported by the host as an error, never ignored
  }
}

// With both groups in hand empty, takes the top entry as the one of its kind.
void settle() {
  if (has_node_hits() || triangle_group.y != 0u || stack_size == 0u) return;
  --stack_size;
  const uvec2 top = unpackUint2x32(stack_groups[stack_size]);
  if ((top.y & kCwbvhNodeHitMask) != 0u)
    node_group = top;
  else
    triangle_group = top;
}

// Opens the nearest hit internal child of the node group when `wanted`:
// the group keeps its other hits on the stack, and the child's own hits
// become the node group and the triangle group (a lane still holding
// triangles, speculating, pushes the new ones). Called in subgroup-uniform
// control flow; lanes that do not want a node read the root instead.
void visit_node(bool wanted) {
  uint child = 0u;
  if (wanted) {
    const uint bit = findMSB(node_group.y);
    node_group.y &= ~(1u << bit);
    const uint slot = (bit - kCwbvhNodeHitShift) ^ octant_inverse;
    // Internal children are stored in slot order: count those in lower slots.
    child = node_group.x + bitCount(node_group.y & kCwbvhImaskMask & ((1u << slot) - 1u));
    if (has_node_hits()) push(node_group);
  }
  const uint first_pair = child * (kCwbvhNodeWords / 2u);
  const uvec2 h0 = node_pair(first_pair), h1 = node_pair(first_pair + 1u), h2 = node_pair(first_pair + 2u),
              meta = node_pair(first_pair + 3u);
  uvec2 planes[6];  // lo x y z, hi x y z: slot s at byte s
  [[unroll]] for (uint i = 0u; i < 6u; ++i) planes[i] = node_pair(first_pair + kCwbvhPlaneWord / 2u + i);
  if (!wanted) return;
  const vec3 origin = uintBitsToFloat(uvec3(h0, h1.x));
  const uint info = h1.y;
  const vec3 grid = uintBitsToFloat(
      (uvec3(info, info >> kQuantizedExponentShift, info >> (2u * kQuantizedExponentShift)) & kQuantizedExponentMask)
      << kFloatExponentShift);
  uint hits = 0u;
  [[unroll]] for (uint s = 0u; s < kCwbvhArity; ++s) {
    const uint word = s >> 2u, shift = 8u * (s & 3u);
    const uint m = ((s < 4u ? meta.x : meta.y) >> shift) & 0xFFu;
    vec3 q_lo, q_hi;
    [[unroll]] for (uint a = 0u; a < 3u; ++a) {
      q_lo[a] = float(((word == 0u ? planes[a].x : planes[a].y) >> shift) & 0xFFu);
      q_hi[a] = float(((word == 0u ? planes[3u + a].x : planes[3u + a].y) >> shift) & 0xFFu);
    }
    // An empty slot's meta is 0: no bits whatever its box.
    const bool hit = box_entry(fma(q_lo, grid, origin), fma(q_hi, grid, origin)) != kInfinity;
    const bool internal = (m & kCwbvhMetaInternal) == kCwbvhMetaInternal;
    const uint bit = (m & kCwbvhMetaIndexMask) ^ (internal ? octant_inverse : 0u);
    if (hit) hits |= (m >> kCwbvhMetaCountShift) << bit;
    if (COUNTERS) tested_boxes += m != 0u ? 1u : 0u;
  }
  if (COUNTERS) ++visited_nodes;
  node_group = uvec2(h2.x, (hits & kCwbvhNodeHitMask) | (info >> kCwbvhImaskShift));
  const uvec2 triangles = uvec2(h2.y, hits & kCwbvhTriangleHitMask);
  if (triangles.y != 0u) {
    if (triangle_group.y == 0u)
      triangle_group = triangles;
    else
      push(triangles);  // postponed (Ylitie et al.'s triangle postponing)
  }
  settle();
}

// One round of speculative while-while traversal (as traversal.glsl): node
// groups until every lane still traversing has triangles to test, then the
// triangles, one per lane per iteration.
void traverse_round(bool has_ray) {
  while (true) {
    // A lane with triangles in hand speculates (opens another node, pushing
    // what it finds) only while half the stack is free, so postponed groups
    // never take the room the descent needs. Counting kernels do not
    // speculate: a lane tests its triangles before it opens another node,
    // so its counts are its own ray's (exact regression figures).
    const bool speculating = !COUNTERS && stack_size + 2u <= STACK_SIZE / 2u;
    const bool opening = has_ray && has_node_hits() && (triangle_group.y == 0u || speculating);
    if (!subgroupAny(opening)) break;
    visit_node(opening);
    if (subgroupAll(!(has_ray && has_node_hits()) || triangle_group.y != 0u)) break;
  }
  while (true) {
    const bool testing = has_ray && triangle_group.y != 0u;
    if (!subgroupAny(testing)) break;
    uint index = 0u;
    if (testing) {
      const uint bit = findMSB(triangle_group.y);
      triangle_group.y &= ~(1u << bit);
      index = triangle_group.x + bit;
      if (COUNTERS) ++tested_triangles;
    }
    intersect_triangle(index, testing);
    if (testing) settle();  // the next triangle group may be on the stack
  }
}

#endif
