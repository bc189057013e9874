#version 460
#extension GL_GOOGLE_include_directive : require
// values[i] = i.
#include "common/build_common.glsl"

layout(std430, binding = 0) writeonly buffer Values { uint values[]; };
layout(push_constant) uniform Push { CountParams p; };

void main() {
  const uint i = global_index();
  if (i < p.count) values[i] = i;
}
