// Push-constant blocks of the build shaders, shared by C++ and GLSL.
// A shader declares: layout(push_constant) uniform Push { XxxParams p; };
#ifndef WBVH_BUILD_PARAMS_H
#define WBVH_BUILD_PARAMS_H

#ifdef __cplusplus
#include <cstdint>
namespace wbvh::gpu {
using uint = std::uint32_t;
#endif

// Specialization constants of the build kernels (constant_id; the host's
// PipelineDesc.specialization lists them in id order) and the defaults the
// shaders declare, which are BuildConfig's (params/build_config.h).
#define WBVH_SPEC_PLOC_RADIUS 0u  // bvh/ploc_nearest.glsl (ploc.comp, ploc_iteration.comp)
#define WBVH_SPEC_WIDEN_ARITY 0u  // bvh/widen.glsl (widen.comp, widen_level.comp)
#define WBVH_DEFAULT_PLOC_RADIUS 16u
#define WBVH_DEFAULT_ARITY 4u

// Workgroup size of every build kernel (one invocation per element unless
// a shader says otherwise); dispatches beyond the X limit wrap into Y.
#define WBVH_BUILD_WORKGROUP 256u
// Kernels whose invocations each walk a stripe of elements (PLOC++) have
// few invocations: small workgroups still spread them over CPU threads.
#define WBVH_STRIPE_WORKGROUP 32u

struct CountParams {  // kernels that only need an element count
  uint count;
};

// The centroid bounds (triangle_bounds.comp) as six order-preserving uint
// images (ordered_bits): the minimum inverted, so that both start at 0 and
// grow by atomicMax; then the scale morton.comp used, per axis.
#define WBVH_BOUNDS_WORDS 9u
struct MortonParams {
  uint count;
};

// LSD radix sort (bvh/radix_sort.h), 8 bits a pass, in blocks of
// consecutive keys whose digit counts are stored digit-major:
// counts[digit * blocks + block]. GPUs: a block is a workgroup's tile of
// WBVH_RADIX_TILE keys, WBVH_RADIX_ITEMS per invocation, and the scatter
// keeps a 16-bit count per (subgroup, digit) in shared memory, for
// subgroups of at least WBVH_RADIX_MIN_SUBGROUP lanes. CPU drivers: a block
// is one invocation's chunk of `chunk_size` keys. (A stable sort has one
// result, so the block shape never changes the BVH.)
#define WBVH_RADIX_BITS 8u
#define WBVH_RADIX_DIGITS 256u
#define WBVH_RADIX_WORKGROUP 128u
#define WBVH_RADIX_ITEMS 16u
#define WBVH_RADIX_TILE (WBVH_RADIX_WORKGROUP * WBVH_RADIX_ITEMS)
#define WBVH_RADIX_MIN_SUBGROUP 4u
struct RadixParams {
  uint count;
  uint blocks;
  uint chunk_size;  // chunks only
  uint shift;
};

struct ScanParams {
  uint count;       // elements to scan
  uint total_slot;  // where the block's total goes (top level only)
  uint write_total; // 1 for the last level: write the grand total
};

// The kernels read and write a BinaryNode (layout.h) as two uvec4, (min,
// left) and (max, right): CPU drivers access memory lane by lane, one
// access per vector rather than per word. Each node's leaf-collapse values
// (bvh/README.md, step 4) are one uvec2: (cost bits, triangle count, with
// WBVH_COLLAPSIBLE set when the node is collapsible).
#define WBVH_COLLAPSIBLE 0x80000000u

struct LeafParams {
  uint count;  // N
  float ci;
};

// Persistent kernels (bvh/persistent.glsl): word offsets in their Globals
// buffer, zeroed before each dispatch. Occupancy discovery and the
// device-wide barrier, then the kernel's own state, then one look-back slot
// per launched workgroup (aggregate x, y, inclusive x, y, tag).
#define WBVH_PG_POLL 0u
#define WBVH_PG_DISCOVERED 1u
#define WBVH_PG_ARRIVED 2u
#define WBVH_PG_GENERATION 3u
#define WBVH_PG_LOOKBACK 24u
#define WBVH_PG_LOOKBACK_WORDS 5u
// The kernels' state words. PLOC++: iterations run, openable nodes made,
// and the cluster count of the next iteration (two words, by parity).
#define WBVH_PG_PLOC_ITERATIONS 4u
#define WBVH_PG_PLOC_OPENABLE 5u
#define WBVH_PG_PLOC_COUNT 6u
// Wide conversion: levels run, and per level (two words each, by parity)
// its entries, the wide index of its first node and its first triangle.
#define WBVH_PG_WIDEN_LEVELS 4u
#define WBVH_PG_WIDEN_ENTRIES 6u
#define WBVH_PG_WIDEN_NEXT_BASE 8u
#define WBVH_PG_WIDEN_TRIANGLE_BASE 10u
// Recorded loops (ploc_iteration.comp, widen_level.comp): per iteration or
// level (by parity) the workgroup tickets taken.
#define WBVH_PG_TICKETS 12u

// PLOC++ in one persistent dispatch (ploc.comp: the list split evenly over
// the participants' lanes, a stripe each) or two dispatches per iteration
// recorded ahead (ploc_iteration.comp: stripes of `stripe`); the
// radius is their specialization constant WBVH_SPEC_PLOC_RADIUS.
#define WBVH_PLOC_MAX_RADIUS 64u
// PLOC++'s treelet restructuring (bvh/README.md; bvh/treelet.comp): entries
// per treelet, at most 7 (a subgroup keeps a cost per subset of them).
#define WBVH_TREELET_MAX_LEAVES 7u
// Defaults: bvh/README.md, "Treelet restructuring" (the dragon's SAH within
// 10% of binned SAH's at 1.05-1.25x the unrestructured build's time).
#define WBVH_DEFAULT_TREELET_LEAVES 7u
#define WBVH_DEFAULT_TREELET_MIN_TRIANGLES 64u
// A subgroup restructures one treelet at a time, its cost table (2^7 floats)
// in shared memory; the workgroup is a subgroup of the device's default size,
// at most WBVH_TREELET_MAX_WORKGROUP (16 KiB of tables, the least that Vulkan
// guarantees).
#define WBVH_TREELET_MAX_WORKGROUP 32u
struct PlocParams {
  uint count;  // N: the first list's clusters
  uint discovery_window, discovery_target;  // persistent only
  float ct, ci;  // leaf collapse of the new nodes (CollapseParams)
  uint max_leaf_size;
  uint iteration, stripe, phase;  // recorded only; phase 0: nearest neighbours, 1: merge and compact
};

struct TreeletParams {
  uint leaf_count;  // N
  uint root;
  float ct, ci;     // leaf collapse of the nodes rewritten (CollapseParams)
  uint max_leaf_size;
  uint leaves;      // entries per treelet, 3..WBVH_TREELET_MAX_LEAVES
  uint min_triangles;  // treelets only at nodes with at least this many triangles below
  uint stripe;      // treelet.comp: walks per lane
};

struct CollapseParams {
  uint leaf_count;  // N
  uint root;
  float ct, ci;
  uint max_leaf_size;
};

// The wide conversion in one persistent dispatch (widen.comp) or one
// dispatch per level recorded ahead (widen_level.comp: runs of `run`
// entries per lane); the arity is their specialization constant 0.
struct WidenParams {
  uint leaf_count;  // N: binary nodes >= N are internal
  uint root;        // binary root: level 0 is (root, wide node 0)
  uint capacity;    // wide nodes there is room for: the openable binary nodes + 1
  uint discovery_window, discovery_target;  // persistent only
  uint level, run;  // recorded only
};

// The CWBVH encoder (bvh/cwbvh_encode.h) in one persistent dispatch
// (cwbvh_encode.comp) or one dispatch per level recorded ahead
// (cwbvh_encode_level.comp: runs of `run` entries per lane), level by level
// as the wide conversion, with its state words at the same offsets (levels
// run, and per level by parity its entries, first node and first triangle;
// the recorded levels' tickets), then the encoding's statistics: leaves
// split into slots and into nodes, the leaf-slot histogram by triangle count
// (entry 0 unused), and the complement of the smallest node index whose
// boxes span more than float range (0: none).
#define WBVH_PG_CWBVH_LEVELS WBVH_PG_WIDEN_LEVELS
#define WBVH_PG_CWBVH_ENTRIES WBVH_PG_WIDEN_ENTRIES
#define WBVH_PG_CWBVH_NEXT_BASE WBVH_PG_WIDEN_NEXT_BASE
#define WBVH_PG_CWBVH_TRIANGLE_BASE WBVH_PG_WIDEN_TRIANGLE_BASE
#define WBVH_PG_CWBVH_SPLIT_INTO_SLOTS 14u
#define WBVH_PG_CWBVH_SPLIT_INTO_NODES 15u
#define WBVH_PG_CWBVH_HISTOGRAM 16u
#define WBVH_PG_CWBVH_FAILED_NODE 20u
#define WBVH_PG_CWBVH_STATE_WORDS 21u
struct CwbvhEncodeParams {
  uint capacity;  // CWBVH nodes there is room for
  uint discovery_window, discovery_target;  // persistent only
  uint level, run;  // recorded only; run: the least entries per lane
};

#ifdef __cplusplus
}  // namespace wbvh::gpu
#endif
#endif  // WBVH_BUILD_PARAMS_H
