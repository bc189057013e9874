// Push-constant blocks of the build shaders, shared by C++ and GLSL.
// A shader declares: layout(push_constant) uniform Push { XxxParams p; };
#ifndef WBVH_BUILD_PARAMS_H
#define WBVH_BUILD_PARAMS_H

#ifdef __cplusplus
#include <cstdint>
namespace wbvh::gpu {
using uint = std::uint32_t;
#endif

// Workgroup size of every build kernel (one invocation per element unless
// a shader says otherwise); dispatches beyond the X limit wrap into Y.
#define WBVH_BUILD_WORKGROUP 256u
// Kernels whose invocations each walk a stripe of elements (PLOC++) have
// few invocations: small workgroups still spread them over CPU threads.
#define WBVH_STRIPE_WORKGROUP 32u

struct CountParams {  // kernels that only need an element count
  uint count;
};

struct MortonParams {
  uint count;
  float cmin_x, cmin_y, cmin_z;  // centroid bounds' minimum
  float scale_x, scale_y, scale_z;  // 1024 / extent, computed on the host (correctly rounded)
};

// LSD radix sort: each invocation owns a chunk of `chunk_size` consecutive
// elements; counts are stored digit-major: counts[digit * chunks + chunk].
// (A stable sort has one result, so the chunk size never changes the BVH.)
#define WBVH_RADIX_BITS 8u
#define WBVH_RADIX_DIGITS 256u
struct RadixParams {
  uint count;
  uint chunks;
  uint chunk_size;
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

// PLOC++: each invocation handles a stripe of consecutive positions of the
// cluster list (at least the radius long: ploc_compact.comp relies on it).
// The radius is the nearest-neighbour kernel's specialization constant 0.
#define WBVH_PLOC_MAX_RADIUS 64u
struct PlocParams {
  uint count;       // clusters in the current list
  uint stripe;      // positions per invocation
  uint next_node;   // index of the first node this iteration creates
  float ct, ci;     // leaf collapse of the new nodes (CollapseParams)
  uint max_leaf_size;
};

struct CollapseParams {
  uint leaf_count;  // N
  uint root;
  float ct, ci;
  uint max_leaf_size;
};

// The arity is the widen kernels' specialization constant 0.
struct WidenParams {
  uint entries;       // wide nodes made at this level
  uint leaf_count;    // N: binary nodes >= N are internal
  uint next_base;     // wide index of the next level's first node
  uint triangle_base; // first reordered triangle of this level's leaves
};

#ifdef __cplusplus
}  // namespace wbvh::gpu
#endif
#endif  // WBVH_BUILD_PARAMS_H
