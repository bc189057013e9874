// Buffers, push constants and specialization constants shared by every trace
// kernel. The bindings are the same for all of them, so the host pushes one
// list of seven buffers for each dispatch (trace/gpu_tracer.cpp).
#ifndef WBVH_TRACE_RESOURCES_GLSL
#define WBVH_TRACE_RESOURCES_GLSL

#include "common/layout.h"

layout(local_size_x_id = 0, local_size_y_id = 1, local_size_z = 1) in;
layout(constant_id = 2) const uint ARITY = 4;             // 2, 4, 6 or 8
layout(constant_id = 3) const uint STACK_SIZE = 64;       // traversal stack entries per ray
layout(constant_id = 4) const bool COUNTERS = false;      // count nodes, boxes, triangles
layout(constant_id = 5) const uint FETCH_THRESHOLD = 20;  // refill a subgroup below this many busy lanes

// The single kernel hands data between workgroups inside one dispatch, so
// its writes must bypass incoherent caches.
#ifndef TRACE_COHERENT
#define TRACE_COHERENT
#endif

layout(std430, binding = 0) readonly buffer Nodes { uint nodes[]; };
layout(std430, binding = 1) readonly buffer Triangles { Triangle triangles[]; };
layout(std430, binding = 2) TRACE_COHERENT buffer Rays { Ray rays[]; };
layout(std430, binding = 3) TRACE_COHERENT buffer Hits { Hit hits[]; };
layout(std430, binding = 4) TRACE_COHERENT buffer Paths { PathState paths[]; };
layout(std430, binding = 5) coherent buffer State { TraceGlobals globals; TraceSlot slots[]; };
layout(std430, binding = 6) TRACE_COHERENT buffer Image { float image[]; };  // RGB sums per pixel

layout(push_constant) uniform Push { TracePush pc; };

const uint kWorkgroupInvocations = gl_WorkGroupSize.x * gl_WorkGroupSize.y;
const float kInfinity = 1.0 / 0.0;

// Launch `slot` = sample * (bounces + 1) + bounce; its rays, paths and hits
// live in regions that rotate so a launch never overwrites what it reads.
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
