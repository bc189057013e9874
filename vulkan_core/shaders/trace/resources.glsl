// Buffers, push constants and specialization constants shared by every trace
// kernel, bound and numbered as common/layout.h names them (kBinding*,
// kSpec*). The bindings are the same for all kernels, so the host pushes one
// list of kTraceBufferCount buffers for each dispatch (trace/gpu_tracer.cpp).
// The nodes and triangles bindings are in the set layout for its sake (the
// Slang kernel shares it); the kernels read the BVH through the device
// addresses in the push constants.
#ifndef WBVH_TRACE_RESOURCES_GLSL
#define WBVH_TRACE_RESOURCES_GLSL

#extension GL_EXT_buffer_reference : require
#extension GL_EXT_buffer_reference_uvec2 : require
#extension GL_EXT_shader_explicit_arithmetic_types_int64 : require
#include "common/layout.h"

layout(local_size_x_id = kSpecWorkgroupX, local_size_y_id = kSpecWorkgroupY, local_size_z = 1) in;
layout(constant_id = kSpecArity) const uint ARITY = 4;                      // 2, 4, 6 or 8
// The default is the registry's entries for the kernel's variant and language
// (CMake defines it from src/params/variants.json; the host specializes it
// anyway); the kernels without a stack of ours (generate, shade, the driver's
// ray queries) get 1.
#ifndef WBVH_STACK_SIZE_DEFAULT
#define WBVH_STACK_SIZE_DEFAULT 1
#endif
layout(constant_id = kSpecStackSize) const uint STACK_SIZE = WBVH_STACK_SIZE_DEFAULT;  // traversal stack entries per ray
layout(constant_id = kSpecCounters) const bool COUNTERS = false;            // count nodes, boxes, triangles
layout(constant_id = kSpecFetchThreshold) const uint FETCH_THRESHOLD = 20;  // refill below this many busy lanes
layout(constant_id = kSpecQuantized) const bool QUANTIZED = false;          // nodes in the quantized layout (layout.h)
layout(constant_id = kSpecStackEntry) const uint STACK_ENTRY = kStackEntryNode;  // what a stack entry holds (layout.h)
layout(constant_id = kSpecTestTraversalSpin) const uint TEST_TRAVERSAL_SPIN = 0;  // test hook (layout.h)
layout(constant_id = kSpecTestCountSpeculation) const bool TEST_COUNT_SPECULATION = false;  // test hook (layout.h)

// The single kernel hands data between workgroups inside one dispatch, so
// its writes must bypass incoherent caches.
#ifndef TRACE_COHERENT
#define TRACE_COHERENT
#endif

// The BVH is read through buffer references, 8 bytes at a time where the
// layout allows: CPU drivers emulate each load lane by lane, so fewer, wider
// loads are cheaper (and GPUs load 8 bytes as fast as 4).
layout(buffer_reference, std430, buffer_reference_align = 4) readonly buffer Words { uint words[]; };
layout(buffer_reference, std430, buffer_reference_align = 8) readonly buffer WordPairs { uint64_t pairs[]; };
layout(buffer_reference, std430, buffer_reference_align = 4) readonly buffer TriangleList { Triangle list[]; };
layout(std430, binding = kBindingRays) TRACE_COHERENT buffer Rays { Ray rays[]; };
layout(std430, binding = kBindingHits) TRACE_COHERENT buffer Hits { Hit hits[]; };
layout(std430, binding = kBindingPaths) TRACE_COHERENT buffer Paths { PathState paths[]; };
layout(std430, binding = kBindingState) coherent buffer State { TraceGlobals globals; TraceSlot slots[]; };
layout(std430, binding = kBindingImage) TRACE_COHERENT buffer Image { float image[]; };  // RGB sums per pixel

layout(push_constant) uniform Push { TracePush pc; };

Triangle triangle_at(uint index) {
  return TriangleList(uvec2(pc.triangles_address_lo, pc.triangles_address_hi)).list[index];
}

// Words 2p and 2p + 1 of the node buffer (every node has an even number of
// words, so a node starts on a pair).
uvec2 node_pair(uint p) {
  return unpackUint2x32(WordPairs(uvec2(pc.nodes_address_lo, pc.nodes_address_hi)).pairs[p]);
}
uvec2 triangle_pair(uint p) {
  return unpackUint2x32(WordPairs(uvec2(pc.triangles_address_lo, pc.triangles_address_hi)).pairs[p]);
}
uint triangle_word(uint w) { return Words(uvec2(pc.triangles_address_lo, pc.triangles_address_hi)).words[w]; }

const uint kWorkgroupInvocations = gl_WorkGroupSize.x * gl_WorkGroupSize.y;
const float kInfinity = 1.0 / 0.0;

// Launch `slot` = sample * (bounces + 1) + bounce; its rays and paths (one
// region, ray_base) and its hits (hit_base) live in regions that rotate, so
// a launch never overwrites what it reads.
uint launch_slot(uint sample_index, uint bounce) { return sample_index * (pc.bounces + 1u) + bounce; }
uint ray_base(uint slot) { return (slot % pc.ray_regions) * pc.max_rays; }
uint hit_base(uint slot) { return (slot % pc.hit_regions) * pc.max_rays; }

// Adds to a Counter64 in a buffer: the carry out of the low word goes to the
// high word (a macro: atomics need the buffer member itself, not a copy).
#define ADD_COUNTER(counter, value)                          \
  {                                                          \
    const uint added_ = (value);                             \
    const uint before_ = atomicAdd(counter.lo, added_);      \
    if (before_ + added_ < before_) atomicAdd(counter.hi, 1u); \
  }

#endif
