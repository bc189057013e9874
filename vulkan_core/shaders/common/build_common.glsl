// Helpers shared by the build kernels.
#include "common/layout.h"
#include "common/build_params.h"

layout(local_size_x = WBVH_BUILD_WORKGROUP) in;

// Element index of this invocation; large dispatches wrap into Y.
uint global_index() {
  return (gl_WorkGroupID.y * gl_NumWorkGroups.x + gl_WorkGroupID.x) * WBVH_BUILD_WORKGROUP + gl_LocalInvocationID.x;
}

// Half the surface area, exactly as build/README.md writes it.
float box_area(vec3 lo, vec3 hi) {
  precise vec3 d = hi - lo;
  precise float a = d.x * d.y + d.y * d.z + d.z * d.x;
  return a;
}

// Floats mapped to uints with the same order, for atomicMin/atomicMax.
uint ordered_bits(float f) {
  uint u = floatBitsToUint(f);
  return (u & 0x80000000u) != 0u ? ~u : (u | 0x80000000u);
}
float from_ordered_bits(uint u) {
  return uintBitsToFloat((u & 0x80000000u) != 0u ? (u & 0x7FFFFFFFu) : ~u);
}
