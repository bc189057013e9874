#version 460
#extension GL_GOOGLE_include_directive : require
// PLOC++ steps 2-3, counting: per stripe of `stripe` positions, the
// positions that create a node (the lower end of a mutual pair) and those
// of them whose partner lies past the stripe (the pair crosses into the
// next one). Scanned, they give every stripe its first new node and its
// first position in the compacted list (ploc_compact.comp).
#define WBVH_WORKGROUP WBVH_STRIPE_WORKGROUP
#include "bvh/common.glsl"

layout(std430, binding = 0) readonly buffer Nearest { uint nearest[]; };
layout(std430, binding = 1) writeonly buffer Creators { uint creators[]; };
layout(std430, binding = 2) writeonly buffer Crossing { uint crossing[]; };
layout(push_constant) uniform Push { PlocParams p; };

void main() {
  const uint stripe = global_index();
  const uint s = stripe * p.stripe;
  if (s >= p.count) return;
  const uint e = min(s + p.stripe, p.count);
  uint creates = 0u, crosses = 0u;
  for (uint i = s; i < e; ++i) {
    const uint j = nearest[i];
    const bool creator = nearest[j] == i && j > i;
    creates += creator ? 1u : 0u;
    crosses += creator && j >= e ? 1u : 0u;
  }
  creators[stripe] = creates;
  crossing[stripe] = crosses;
}
