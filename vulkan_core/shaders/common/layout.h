// The GPU interface, defined once: the data layouts, the trace kernels'
// descriptor bindings and specialization-constant ids, their push constants,
// and the word offsets and bit fields of the node layouts. Included by the
// C++ host code, the GLSL shaders (#include) and the Slang shaders (through
// Slang's preprocessor): C++ sees plain structs (std430-compatible: scalars
// only, so no vec3 padding rules apply) and checks sizes and offsets with
// static_assert; the shaders see the same fields and constants. The
// reflection test (trace/interface_reflection_test.cpp) checks the compiled
// trace kernels against the bindings and ids named here.
#ifndef WBVH_LAYOUT_H
#define WBVH_LAYOUT_H

#ifdef __cplusplus
#include <cstddef>
#include <cstdint>
namespace wbvh::gpu {
using uint = std::uint32_t;
#define WBVH_CONST constexpr uint
#elif defined(__SLANG__)  // Slang: global constants must be static
#define WBVH_CONST static const uint
#else
#define WBVH_CONST const uint
#endif

// ---------------------------------------------------------------------------
// Triangles: three vertices, 9 floats (36 bytes), in the order the BVH leaves
// reference them after the layout stage.
struct Triangle {
  float v0x, v0y, v0z;
  float v1x, v1y, v1z;
  float v2x, v2y, v2z;
};

// Axis-aligned box, 24 bytes.
struct Aabb {
  float min_x, min_y, min_z;
  float max_x, max_y, max_z;
};

// ---------------------------------------------------------------------------
// Binary BVH produced by the builders (PLOC++, LBVH), 2N-1 nodes for N
// triangles. Leaves occupy [0, N): leaf i is the triangle at sorted (Morton)
// position i. Internal nodes occupy [N, 2N-1). 32 bytes per node.
WBVH_CONST kInvalidIndex = 0xFFFFFFFFu;
struct BinaryNode {
  float min_x, min_y, min_z;
  uint left;   // child node index; for a leaf: the original triangle index
  float max_x, max_y, max_z;
  uint right;  // child node index; kInvalidIndex for a leaf
};

// ---------------------------------------------------------------------------
// Wide (k-ary) BVH for traversal. A node of arity K is a flat run of
// kWideHeaderWords + K * kWideChildWords 32-bit words:
//   word 0: child count (1..K); word 1: reserved, always 0;
//   then per child c (7 words): min_x min_y min_z max_x max_y max_z ref.
// Bytes per node: 8 + 28*K  -> K=2: 64, K=4: 120, K=6: 176, K=8: 232
// (the paper's 8-ary node is 232 bytes).
// Children of one node that are internal nodes are stored contiguously.
WBVH_CONST kWideHeaderWords = 2u;
WBVH_CONST kWideChildWords = 7u;
WBVH_CONST kWideCountWord = 0u;     // node word: the child count
WBVH_CONST kWideReservedWord = 1u;  // node word: always 0
// Words of a child slot (from the slot's first word): its box, an Aabb
// (min x y z at kChildMinWord, max x y z at kChildMaxWord), then its ref.
WBVH_CONST kChildMinWord = 0u;
WBVH_CONST kChildMaxWord = 3u;
WBVH_CONST kChildRefWord = 6u;
// Words of a node of arity k (a macro: GLSL and Slang need it in constant
// expressions of the ARITY specialization constant).
#define WBVH_WIDE_NODE_WORDS(k) (kWideHeaderWords + (k) * kWideChildWords)
// ref: internal child -> its node index (bit 31 clear);
//      leaf child -> bit 31 set, bits 27..30 triangle count (1..15),
//      bits 0..26 first triangle in the reordered triangle buffer.
WBVH_CONST kLeafFlag = 0x80000000u;
WBVH_CONST kLeafCountShift = 27u;
WBVH_CONST kLeafCountMask = 0xFu;
WBVH_CONST kLeafFirstMask = 0x07FFFFFFu;
WBVH_CONST kMaxLeafSize = 15u;

// ---------------------------------------------------------------------------
// Quantized wide node (trace option --nodes quantized; nodes/quantize.h): the
// same tree, child boxes stored as 8-bit offsets on a power-of-two grid
// anchored at the node's lower corner (after Ylitie et al. 2017), so a node
// is 40/56/80/96 bytes instead of 64/120/176/232 for arity 2/4/6/8.
//   words 0..2: origin x y z (float, the node box's lower corner);
//   word 3: bytes 0..2 the biased exponents ex ey ez of the grid steps
//           2^(e-127) per axis, byte 3 the child count;
//   then kQuantizedBoxWords(K) words of boxes: child c's six bytes at byte
//   6c: lo_x lo_y lo_z hi_x hi_y hi_z (grid units; padded to an even count);
//   then K words: the child references, encoded as in the wide node.
// A decoded plane is fma(q, 2^(e-127), origin) in float, and the encoder
// checks in that same arithmetic that every decoded box contains the child.
WBVH_CONST kQuantizedHeaderWords = 4u;
WBVH_CONST kQuantizedOriginWord = 0u;     // words 0..2: the origin x y z
WBVH_CONST kQuantizedInfoWord = 3u;       // the exponents and the child count
WBVH_CONST kQuantizedExponentShift = 8u;  // axis a's exponent: bits [8a, 8a + 8) of the info word
WBVH_CONST kQuantizedExponentMask = 0xFFu;
WBVH_CONST kQuantizedCountShift = 24u;    // the child count: the info word's top byte
WBVH_CONST kQuantizedChildBytes = 6u;     // child c's box: bytes [6c, 6c + 6) of the box words
WBVH_CONST kQuantizedByteShift = 8u;      // byte b of a box word: bits [8b, 8b + 8)
WBVH_CONST kQuantizedByteMask = 0xFFu;
// A biased exponent e shifted into a float's exponent field is the float 2^(e-127).
WBVH_CONST kFloatExponentShift = 23u;
// Box words of a node of arity k (macros, as WBVH_WIDE_NODE_WORDS); they
// start at word kQuantizedHeaderWords, the references right after them.
#define WBVH_QUANTIZED_BOX_WORDS(k) ((3u * (k) + 3u) / 4u * 2u)
#define WBVH_QUANTIZED_REF_WORD(k) (kQuantizedHeaderWords + WBVH_QUANTIZED_BOX_WORDS(k))
#define WBVH_QUANTIZED_NODE_WORDS(k) (WBVH_QUANTIZED_REF_WORD(k) + (k))

// ---------------------------------------------------------------------------
// Compressed wide BVH node (trace option --traversal cwbvh, arity 8;
// nodes/cwbvh.h), Ylitie, Karras & Laine 2017: 80 bytes, children placed in
// slots by the octant of the ray direction they are best reached from.
//   words 0..2: origin p x y z (float);
//   word 3: bytes 0..2 the biased exponents ex ey ez (grid steps 2^(e-127),
//           as the quantized node), byte 3 imask (bit s: slot s holds an
//           internal node);
//   word 4: child base: node index of the first internal child; the
//           internal children follow one another in slot order;
//   word 5: triangle base: the first triangle of the leaf children, whose
//           triangles follow one another in slot order;
//   words 6..7: meta byte of slot s at byte s: 0 for an empty slot; an
//           internal child 001 in bits 5..7 and 24 + s in bits 0..4; a leaf
//           its triangle count in unary in bits 5..7 (001, 011, 111: at most
//           kCwbvhMaxLeafTriangles) and its first triangle's offset from the
//           triangle base in bits 0..4 (below kCwbvhNodeHitShift);
//   words 8..19: six planes of 8 bytes, lo x, lo y, lo z, hi x, hi y, hi z:
//           slot s's grid coordinate at byte s of the plane's two words.
// The traversal's hit mask of a node's children (the paper's node and
// triangle groups): a hit internal child of slot s sets bit
// kCwbvhNodeHitShift + (s ^ octant_inverse), a hit leaf its unary count at
// its offset, so the triangles take bits 0..23 and the internal children,
// in the ray's near-to-far slot order, bits 24..31.
WBVH_CONST kCwbvhArity = 8u;
WBVH_CONST kCwbvhNodeWords = 20u;
WBVH_CONST kCwbvhOriginWord = 0u;
WBVH_CONST kCwbvhInfoWord = 3u;        // the exponents (as kQuantizedExponentShift) and imask
WBVH_CONST kCwbvhImaskShift = 24u;     // imask: the info word's top byte
WBVH_CONST kCwbvhChildBaseWord = 4u;
WBVH_CONST kCwbvhTriangleBaseWord = 5u;
WBVH_CONST kCwbvhMetaWord = 6u;        // two words, slot s at byte s
WBVH_CONST kCwbvhPlaneWord = 8u;       // plane i: words kCwbvhPlaneWord + 2i and + 2i + 1
WBVH_CONST kCwbvhPlaneWords = 2u;
WBVH_CONST kCwbvhMetaCountShift = 5u;  // meta bits 5..7: 001 internal, unary count for a leaf
WBVH_CONST kCwbvhMetaIndexMask = 0x1Fu;
WBVH_CONST kCwbvhMetaInternal = 0x38u;  // (001 << 5) | 24: an internal child's meta is this plus its slot
WBVH_CONST kCwbvhNodeHitShift = 24u;
WBVH_CONST kCwbvhNodeHitMask = 0xFF000000u;
WBVH_CONST kCwbvhTriangleHitMask = 0x00FFFFFFu;
WBVH_CONST kCwbvhImaskMask = 0xFFu;    // a node group's imask: its low byte
WBVH_CONST kCwbvhMaxLeafTriangles = 3u;

// ---------------------------------------------------------------------------
// Descriptor set 0 of every trace kernel: one storage buffer per binding,
// kTraceBufferCount of them, all pushed for each dispatch
// (trace/gpu_tracer.cpp). The kernels read the nodes and triangles through
// the device addresses in TracePush; bindings 0 and 1 keep them in the set.
WBVH_CONST kBindingNodes = 0u;
WBVH_CONST kBindingTriangles = 1u;
WBVH_CONST kBindingRays = 2u;
WBVH_CONST kBindingHits = 3u;
WBVH_CONST kBindingPaths = 4u;
WBVH_CONST kBindingState = 5u;
WBVH_CONST kBindingImage = 6u;
WBVH_CONST kTraceBufferCount = 7u;

// Specialization-constant ids of the trace kernels (GLSL constant_id, Slang
// vk::constant_id, the host's PipelineDesc.specialization in this order).
WBVH_CONST kSpecWorkgroupX = 0u;
WBVH_CONST kSpecWorkgroupY = 1u;
WBVH_CONST kSpecArity = 2u;
WBVH_CONST kSpecStackSize = 3u;
WBVH_CONST kSpecCounters = 4u;
WBVH_CONST kSpecFetchThreshold = 5u;
WBVH_CONST kSpecQuantized = 6u;
WBVH_CONST kSpecStackEntry = 7u;
// A test hook, not a parameter: busy-loop rounds per opened node (0: none);
// the host sets it from WBVH_TEST_TRAVERSAL_SPIN (trace/README.md).
WBVH_CONST kSpecTestTraversalSpin = 8u;
// A test hook, not a parameter: counting kernels speculate as the timed ones
// do (1), so the twins' counters compare the timed kernels' traversal
// decisions; by default (0) they count each ray's own traversal (exact
// regression figures). Set by TraceConfig::test_count_speculation.
WBVH_CONST kSpecTestCountSpeculation = 9u;
WBVH_CONST kTraceSpecCount = 10u;
// What a traversal stack entry holds (kSpecStackEntry): the node reference
// alone (4 bytes, the paper's), or the reference and its box's entry distance
// (8 bytes: entries farther than the closest hit so far are skipped at pop).
WBVH_CONST kStackEntryNode = 0u;
WBVH_CONST kStackEntryNodeDistance = 1u;

// ---------------------------------------------------------------------------
// Path tracing (trace/*.comp). A ray covers [tmin, tmax]; both finite or +inf.
struct Ray {
  float ox, oy, oz, tmin;
  float dx, dy, dz, tmax;
};
// Closest hit of one ray: triangle is the index into the reordered triangle
// buffer, kInvalidIndex for a miss (then t is the ray's tmax).
struct Hit {
  float t;
  uint triangle;
};
// What travels with a path between bounces: its pixel and its throughput.
struct PathState {
  uint pixel;
  float throughput_r, throughput_g, throughput_b;
};
// Exact 64-bit event counts without 64-bit atomics: the low word is added to
// atomically and a carry out of it increments the high word.
struct Counter64 {
  uint lo, hi;
};
// One traversal launch: sample s, bounce b is slot s * (bounces + 1) + b.
// The state buffer is a TraceGlobals followed by one TraceSlot per launch,
// zero-filled before a view is rendered. Both are whole 128-byte lines
// (the largest cache line of the GPUs in view), and the pool's counter
// next_ray has a line of its own: subgroups that read ray_count but get no
// ray from the pool never touch the pool's line (trace/ray_pool.glsl).
struct TraceSlot {
  uint ray_count;       // rays issued for this launch (by generate or shade)
  uint finished;        // rays whose closest hit was written
  uint clock_base;      // shader clock base (0 = unset), see trace/clock.glsl
  uint clock_start_inv; // ~min(start - base): atomicMax on a zero-filled word
  uint clock_end;       // max(end - base)
  Counter64 nodes_visited, boxes_tested, triangles_tested;  // only with COUNTERS
  uint participating_subgroups;  // subgroups that traced a ray (trace/clock.glsl)
  uint participating_workgroups; // workgroups with such a subgroup (trace/clock.glsl)
  uint line_padding[19];
  uint next_ray;        // the ray pool's counter, past the static ranges (trace/ray_pool.glsl)
  uint pool_line_padding[31];
};
struct TraceGlobals {
  uint stack_overflows;    // rays that needed more than STACK_SIZE entries
  uint barrier_arrived;    // single kernel: workgroups at the device-wide barrier
  uint barrier_generation; // single kernel: barriers passed so far
  // Occupancy discovery of the single kernel (trace/single_kernel.glsl):
  // workgroups that arrived at the poll, kDiscoveryPollClosed set once it
  // closed; and the workgroups that arrived before it closed (0 until then).
  uint discovery_poll;
  uint discovered_workgroups;
  uint line_padding[27];   // slots start on a line of their own
};
// Push constants of every trace kernel (at most 128 bytes).
struct TracePush {
  float origin_x, origin_y, origin_z;  // pinhole camera position
  float ray_offset;                    // secondary origins move this far off the surface
  float corner_x, corner_y, corner_z;  // direction through the top-left image corner
  float albedo;                        // diffuse reflectance of every triangle
  float right_x, right_y, right_z;     // direction step per pixel to the right
  uint width;
  float down_x, down_y, down_z;        // direction step per pixel downwards
  uint height;
  uint spp, bounces, sample_index, bounce;  // sample_index/bounce: the launch (separated kernels)
  uint ray_regions;   // ray and path buffers hold this many launches (2, or all when recording)
  uint hit_regions;   // hit buffer likewise (1, or all when recording)
  uint max_rays;      // rays per region = width * height
  uint discovery_window;  // single kernel: polls without a new arrival after which the poll closes,
  uint discovery_target;  // or once this many workgroups arrived (the most the host expects resident)
  uint dispatch_workgroups;  // separated traversal: workgroups launched (their static ray ranges)
  // Device addresses of the wide nodes and the reordered triangles (read
  // through buffer references: CPU drivers turn those into vector gathers).
  uint nodes_address_lo, nodes_address_hi;
  uint triangles_address_lo, triangles_address_hi;
};
WBVH_CONST kTraceSlotWords = 64u;
WBVH_CONST kTraceGlobalsWords = 32u;
// Word offsets of the fields (the Slang kernels address the state buffer word
// by word; C++ checks each against offsetof).
WBVH_CONST kGlobalsStackOverflowsWord = 0u;
WBVH_CONST kGlobalsBarrierArrivedWord = 1u;
WBVH_CONST kGlobalsBarrierGenerationWord = 2u;
WBVH_CONST kGlobalsDiscoveryPollWord = 3u;
WBVH_CONST kGlobalsDiscoveredWorkgroupsWord = 4u;
// Set in TraceGlobals.discovery_poll when the poll closes; the bits below
// it count arrivals (at most 2^31 workgroups are launched).
WBVH_CONST kDiscoveryPollClosed = 0x80000000u;
WBVH_CONST kSlotRayCountWord = 0u;
WBVH_CONST kSlotFinishedWord = 1u;
WBVH_CONST kSlotClockBaseWord = 2u;
WBVH_CONST kSlotClockStartInvWord = 3u;
WBVH_CONST kSlotClockEndWord = 4u;
WBVH_CONST kSlotNodesVisitedWord = 5u;    // a Counter64: lo, then hi
WBVH_CONST kSlotBoxesTestedWord = 7u;
WBVH_CONST kSlotTrianglesTestedWord = 9u;
WBVH_CONST kSlotParticipatingSubgroupsWord = 11u;
WBVH_CONST kSlotParticipatingWorkgroupsWord = 12u;
WBVH_CONST kSlotNextRayWord = 32u;        // 128 bytes in: a line of its own
WBVH_CONST kCounter64HighWord = 1u;       // Counter64.hi, after .lo

#ifdef __cplusplus
constexpr uint wide_node_words(uint arity) { return WBVH_WIDE_NODE_WORDS(arity); }
constexpr uint quantized_box_words(uint arity) { return WBVH_QUANTIZED_BOX_WORDS(arity); }
constexpr uint quantized_ref_word(uint arity) { return WBVH_QUANTIZED_REF_WORD(arity); }
constexpr uint quantized_node_words(uint arity) { return WBVH_QUANTIZED_NODE_WORDS(arity); }
static_assert(quantized_node_words(2) == 10 && quantized_node_words(4) == 14 && quantized_node_words(6) == 20 &&
              quantized_node_words(8) == 24);
constexpr uint wide_node_bytes(uint arity) { return 4u * wide_node_words(arity); }
constexpr uint make_leaf_ref(uint first, uint count) {
  return kLeafFlag | (count << kLeafCountShift) | first;
}
static_assert(sizeof(Triangle) == 36 && sizeof(Aabb) == 24 && sizeof(BinaryNode) == 32);
static_assert(wide_node_bytes(8) == 232);
// A child slot is an Aabb and its ref; the GLSL kernel's load_child_pair
// unpacks two slots from seven word pairs in this order.
static_assert(kChildMinWord == offsetof(Aabb, min_x) / 4 && kChildMaxWord == offsetof(Aabb, max_x) / 4 &&
              kChildRefWord == sizeof(Aabb) / 4 && kWideChildWords == kChildRefWord + 1);
static_assert(kWideHeaderWords == 2 && kWideCountWord < kWideHeaderWords && kWideReservedWord < kWideHeaderWords);
// The quantized header: origin, then the info word; exponents and count fit it.
static_assert(kQuantizedInfoWord == kQuantizedOriginWord + 3 && kQuantizedHeaderWords == kQuantizedInfoWord + 1);
static_assert(3 * kQuantizedExponentShift <= kQuantizedCountShift && kQuantizedCountShift + 8 == 32);
static_assert(kQuantizedChildBytes == 6 && 4 * kQuantizedByteShift == 32);
// The CWBVH node: 80 bytes, fields in word order, planes after the header.
static_assert(4 * kCwbvhNodeWords == 80 && kCwbvhNodeWords % 2 == 0);
static_assert(kCwbvhInfoWord == kCwbvhOriginWord + 3 && kCwbvhChildBaseWord == kCwbvhInfoWord + 1 &&
              kCwbvhTriangleBaseWord == kCwbvhChildBaseWord + 1 && kCwbvhMetaWord == kCwbvhTriangleBaseWord + 1 &&
              kCwbvhPlaneWord == kCwbvhMetaWord + 2 && kCwbvhPlaneWord + 6 * kCwbvhPlaneWords == kCwbvhNodeWords);
static_assert(3 * kQuantizedExponentShift <= kCwbvhImaskShift && kCwbvhImaskShift + 8 == 32);
static_assert(kCwbvhMetaInternal == ((1u << kCwbvhMetaCountShift) | kCwbvhNodeHitShift) &&
              kCwbvhNodeHitShift + kCwbvhArity == 32 && (kCwbvhNodeHitMask | kCwbvhTriangleHitMask) == 0xFFFFFFFFu);
// Every leaf slot of a node fits the triangle bits; a leaf of the build splits into at most 8 slots.
static_assert(kCwbvhArity * kCwbvhMaxLeafTriangles == kCwbvhNodeHitShift &&
              kMaxLeafSize <= kCwbvhArity * kCwbvhMaxLeafTriangles);
static_assert(sizeof(Ray) == 32 && sizeof(Hit) == 8 && sizeof(PathState) == 16);
static_assert(sizeof(TraceSlot) == 4 * kTraceSlotWords && sizeof(TraceGlobals) == 4 * kTraceGlobalsWords);
static_assert(sizeof(TraceGlobals) % 128 == 0 && sizeof(TraceSlot) % 128 == 0 &&
              offsetof(TraceSlot, next_ray) % 128 == 0 && offsetof(TraceSlot, next_ray) > 0);
static_assert(offsetof(TraceGlobals, stack_overflows) == 4 * kGlobalsStackOverflowsWord &&
              offsetof(TraceGlobals, barrier_arrived) == 4 * kGlobalsBarrierArrivedWord &&
              offsetof(TraceGlobals, barrier_generation) == 4 * kGlobalsBarrierGenerationWord &&
              offsetof(TraceGlobals, discovery_poll) == 4 * kGlobalsDiscoveryPollWord &&
              offsetof(TraceGlobals, discovered_workgroups) == 4 * kGlobalsDiscoveredWorkgroupsWord);
static_assert(offsetof(TraceSlot, ray_count) == 4 * kSlotRayCountWord &&
              offsetof(TraceSlot, next_ray) == 4 * kSlotNextRayWord &&
              offsetof(TraceSlot, finished) == 4 * kSlotFinishedWord &&
              offsetof(TraceSlot, clock_base) == 4 * kSlotClockBaseWord &&
              offsetof(TraceSlot, clock_start_inv) == 4 * kSlotClockStartInvWord &&
              offsetof(TraceSlot, clock_end) == 4 * kSlotClockEndWord &&
              offsetof(TraceSlot, nodes_visited) == 4 * kSlotNodesVisitedWord &&
              offsetof(TraceSlot, boxes_tested) == 4 * kSlotBoxesTestedWord &&
              offsetof(TraceSlot, triangles_tested) == 4 * kSlotTrianglesTestedWord &&
              offsetof(TraceSlot, participating_subgroups) == 4 * kSlotParticipatingSubgroupsWord &&
              offsetof(TraceSlot, participating_workgroups) == 4 * kSlotParticipatingWorkgroupsWord &&
              offsetof(Counter64, hi) == 4 * kCounter64HighWord);
static_assert(sizeof(TracePush) <= 128);
}  // namespace wbvh::gpu
#undef WBVH_CONST
#else
// The same sizes as functions, for the Slang modules (which do not see each
// other's macros). Slang folds a call into a compile-time loop bound
// ([ForceUnroll]) only when it is inlined before the loops unroll, which
// [ForceInline] does too late (Slang 2026.12: "loop unrolling failed").
#ifdef __SLANG__
#define WBVH_SIZE_FUNCTION [__unsafeForceInlineEarly] uint
#else
#define WBVH_SIZE_FUNCTION uint
#endif
WBVH_SIZE_FUNCTION wide_node_words(uint arity) { return WBVH_WIDE_NODE_WORDS(arity); }
WBVH_SIZE_FUNCTION quantized_box_words(uint arity) { return WBVH_QUANTIZED_BOX_WORDS(arity); }
WBVH_SIZE_FUNCTION quantized_ref_word(uint arity) { return WBVH_QUANTIZED_REF_WORD(arity); }
WBVH_SIZE_FUNCTION quantized_node_words(uint arity) { return WBVH_QUANTIZED_NODE_WORDS(arity); }
#undef WBVH_SIZE_FUNCTION
#endif

#endif  // WBVH_LAYOUT_H
