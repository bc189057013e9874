#version 460
#extension GL_GOOGLE_include_directive : require
// The CWBVH's triangles in its own order, one per invocation, after the
// encoder (cwbvh_encode*.comp) left each one's wide position: the triangle
// and its original index. Recorded after each batch of the wide conversion
// as the encoder is, it does nothing until the encoder has ended.
#include "bvh/common.glsl"

layout(std430, binding = 0) readonly buffer EncoderGlobals { uint encoder_state[]; };
layout(std430, binding = 1) readonly buffer WideTriangles { Triangle wide_triangles[]; };
layout(std430, binding = 2) readonly buffer WideIds { uint wide_ids[]; };
layout(std430, binding = 3) writeonly buffer CwbvhTriangles { Triangle cwbvh_triangles[]; };
layout(std430, binding = 4) buffer CwbvhIds { uint cwbvh_ids[]; };  // in: the wide position; out: the original index
layout(push_constant) uniform Push { CountParams p; };  // count = N

void main() {
  const uint levels = encoder_state[WBVH_PG_CWBVH_LEVELS];
  if (levels == 0u || encoder_state[WBVH_PG_CWBVH_ENTRIES + (levels & 1u)] != 0u) return;
  const uint u = global_index();
  if (u >= p.count) return;
  const uint source = cwbvh_ids[u];
  cwbvh_triangles[u] = wide_triangles[source];
  cwbvh_ids[u] = wide_ids[source];
}
