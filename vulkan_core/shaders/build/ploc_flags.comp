#version 460
#extension GL_GOOGLE_include_directive : require
// PLOC++: which clusters create a merged node (the lower of a mutual pair)
// and which stay in the list (all but the higher of a mutual pair).
#include "common/build_common.glsl"

layout(std430, binding = 0) readonly buffer Nearest { uint nearest[]; };
layout(std430, binding = 1) writeonly buffer Creates { uint creates[]; };
layout(std430, binding = 2) writeonly buffer Keeps { uint keeps[]; };
layout(push_constant) uniform Push { PlocParams p; };

void main() {
  const uint i = global_index();
  if (i >= p.count) return;
  const uint j = nearest[i];
  const bool mutual = nearest[j] == i;
  creates[i] = mutual && i < j ? 1u : 0u;
  keeps[i] = mutual && i > j ? 0u : 1u;
}
