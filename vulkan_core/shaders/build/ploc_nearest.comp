#version 460
#extension GL_GOOGLE_include_directive : require
// PLOC++: nearest neighbour of every cluster within the radius, by the
// strict order (merged area, lower position, higher position).
#include "common/build_common.glsl"

layout(std430, binding = 0) readonly buffer Clusters { uint clusters[]; };
layout(std430, binding = 1) readonly buffer Nodes { BinaryNode nodes[]; };
layout(std430, binding = 2) writeonly buffer Nearest { uint nearest[]; };
layout(push_constant) uniform Push { PlocParams p; };

void main() {
  const uint i = global_index();
  if (i >= p.count) return;
  const BinaryNode a = nodes[clusters[i]];
  const vec3 a_lo = vec3(a.min_x, a.min_y, a.min_z), a_hi = vec3(a.max_x, a.max_y, a.max_z);
  const uint first = i >= p.radius ? i - p.radius : 0u;
  const uint last = min(p.count - 1u, i + p.radius);
  float best_area = 1.0 / 0.0;
  uint best = kInvalidIndex;
  for (uint j = first; j <= last; ++j) {
    if (j == i) continue;
    const BinaryNode b = nodes[clusters[j]];
    const float area = box_area(min(a_lo, vec3(b.min_x, b.min_y, b.min_z)), max(a_hi, vec3(b.max_x, b.max_y, b.max_z)));
    // Candidates come in increasing j, so for equal areas the first one has the
    // smaller (min(i,j), max(i,j)) pair: keep it.
    if (best == kInvalidIndex || area < best_area) {
      best_area = area;
      best = j;
    }
  }
  nearest[i] = best;
}
