// Data layouts shared by the C++ host code and the GLSL shaders.
// Included by both: C++ sees plain structs (std430-compatible: scalars only,
// so no vec3 padding rules apply), GLSL sees the same fields.
#ifndef WBVH_LAYOUT_H
#define WBVH_LAYOUT_H

#ifdef __cplusplus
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

// ---------------------------------------------------------------------------
// Specialization-constant ids of the trace kernels (GLSL constant_id, Slang
// vk::constant_id, the host's PipelineDesc.specialization in this order).
WBVH_CONST kSpecWorkgroupX = 0u;
WBVH_CONST kSpecWorkgroupY = 1u;
WBVH_CONST kSpecArity = 2u;
WBVH_CONST kSpecStackSize = 3u;
WBVH_CONST kSpecCounters = 4u;
WBVH_CONST kSpecFetchThreshold = 5u;
WBVH_CONST kSpecQuantized = 6u;
WBVH_CONST kTraceSpecCount = 7u;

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
// zero-filled before a view is rendered.
struct TraceSlot {
  uint ray_count;       // rays issued for this launch (by generate or shade)
  uint next_ray;        // persistent threads' fetch counter
  uint finished;        // rays whose closest hit was written
  uint clock_base;      // shader clock base (0 = unset), see trace/clock.glsl
  uint clock_start_inv; // ~min(start - base): atomicMax on a zero-filled word
  uint clock_end;       // max(end - base)
  Counter64 nodes_visited, boxes_tested, triangles_tested;  // only with COUNTERS
};
struct TraceGlobals {
  uint stack_overflows;    // rays that needed more than STACK_SIZE entries
  uint barrier_arrived;    // single kernel: workgroups at the device-wide barrier
  uint barrier_generation; // single kernel: barriers passed so far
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
  uint workgroups;    // single kernel: workgroups taking part in device-wide barriers
  // Device addresses of the wide nodes and the reordered triangles (read
  // through buffer references: CPU drivers turn those into vector gathers).
  uint nodes_address_lo, nodes_address_hi;
  uint triangles_address_lo, triangles_address_hi;
};
WBVH_CONST kTraceSlotWords = 12u;
WBVH_CONST kTraceGlobalsWords = 3u;

#ifdef __cplusplus
constexpr uint wide_node_words(uint arity) { return kWideHeaderWords + arity * kWideChildWords; }
constexpr uint quantized_box_words(uint arity) { return (3u * arity + 3u) / 4u * 2u; }
constexpr uint quantized_node_words(uint arity) { return kQuantizedHeaderWords + quantized_box_words(arity) + arity; }
static_assert(quantized_node_words(2) == 10 && quantized_node_words(4) == 14 && quantized_node_words(6) == 20 &&
              quantized_node_words(8) == 24);
constexpr uint wide_node_bytes(uint arity) { return 4u * wide_node_words(arity); }
constexpr uint make_leaf_ref(uint first, uint count) {
  return kLeafFlag | (count << kLeafCountShift) | first;
}
static_assert(sizeof(Triangle) == 36 && sizeof(Aabb) == 24 && sizeof(BinaryNode) == 32);
static_assert(wide_node_bytes(8) == 232);
static_assert(sizeof(Ray) == 32 && sizeof(Hit) == 8 && sizeof(PathState) == 16);
static_assert(sizeof(TraceSlot) == 4 * kTraceSlotWords && sizeof(TraceGlobals) == 4 * kTraceGlobalsWords);
static_assert(sizeof(TracePush) <= 128);
}  // namespace wbvh::gpu
#undef WBVH_CONST
#else
uint wide_node_words(uint arity) { return kWideHeaderWords + arity * kWideChildWords; }
uint quantized_box_words(uint arity) { return (3u * arity + 3u) / 4u * 2u; }
uint quantized_node_words(uint arity) { return kQuantizedHeaderWords + quantized_box_words(arity) + arity; }
#endif

#endif  // WBVH_LAYOUT_H
