// Helpers shared by the build kernels.
#include "common/layout.h"
#include "bvh/params.h"

// Kernels whose invocations each walk a stripe of elements define
// WBVH_WORKGROUP as WBVH_STRIPE_WORKGROUP before including this file; those
// sized by the host define WBVH_WORKGROUP_SPECIALIZED (constant_id 0).
#ifdef WBVH_WORKGROUP_SPECIALIZED
layout(local_size_x_id = 0) in;
#define WBVH_WORKGROUP gl_WorkGroupSize.x
#else
#ifndef WBVH_WORKGROUP
#define WBVH_WORKGROUP WBVH_BUILD_WORKGROUP
#endif
layout(local_size_x = WBVH_WORKGROUP) in;
#endif

// Element index of this invocation; large dispatches wrap into Y.
uint global_index() {
  return (gl_WorkGroupID.y * gl_NumWorkGroups.x + gl_WorkGroupID.x) * WBVH_WORKGROUP + gl_LocalInvocationID.x;
}

// Half the surface area, exactly as bvh/README.md writes it.
float box_area(vec3 lo, vec3 hi) {
  precise vec3 d = hi - lo;
  precise float a = d.x * d.y + d.y * d.z + d.z * d.x;
  return a;
}

// union(a, b) of bvh/README.md, with its operand rule spelled out: a
// compare and a select, where CPU drivers' min/max also handle NaN.
vec3 box_min(vec3 x, vec3 y) { return mix(x, y, lessThan(y, x)); }
vec3 box_max(vec3 x, vec3 y) { return mix(x, y, lessThan(x, y)); }

// The leaf-collapse values of an internal node (bvh/README.md, step 4)
// from its area and its children's values, packed as in build_params.h.
uvec2 collapse_values(float area, uvec2 left, uvec2 right, float ct, float ci, uint max_leaf_size) {
  const uint prims = (left.y & ~WBVH_COLLAPSIBLE) + (right.y & ~WBVH_COLLAPSIBLE);
  precise float keep = ct * area + (uintBitsToFloat(left.x) + uintBitsToFloat(right.x));
  precise float as_leaf = (ci * area) * float(prims);
  const bool collapsible = prims <= max_leaf_size && as_leaf <= keep;
  return uvec2(floatBitsToUint(collapsible ? as_leaf : keep), prims | (collapsible ? WBVH_COLLAPSIBLE : 0u));
}

// Floats mapped to uints with the same order, for atomicMin/atomicMax.
uint ordered_bits(float f) {
  uint u = floatBitsToUint(f);
  return (u & 0x80000000u) != 0u ? ~u : (u | 0x80000000u);
}
float from_ordered_bits(uint u) {
  return uintBitsToFloat((u & 0x80000000u) != 0u ? (u & 0x7FFFFFFFu) : ~u);
}
