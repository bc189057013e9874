#version 460
#extension GL_GOOGLE_include_directive : require
// PLOC++: nearest neighbour of every cluster within the radius, by the
// strict order (merged area, lower position, higher position). The
// workgroup's clusters and their neighbours are loaded once into shared
// memory instead of once per pair.
#include "common/build_common.glsl"

layout(std430, binding = 0) readonly buffer Clusters { uint clusters[]; };
layout(std430, binding = 1) readonly buffer Nodes { BinaryNode nodes[]; };
layout(std430, binding = 2) writeonly buffer Nearest { uint nearest[]; };
layout(push_constant) uniform Push { PlocParams p; };

const uint kTile = WBVH_BUILD_WORKGROUP + 2u * WBVH_PLOC_MAX_RADIUS;
shared vec3 tile_lo[kTile];
shared vec3 tile_hi[kTile];

void main() {
  const uint start = (gl_WorkGroupID.y * gl_NumWorkGroups.x + gl_WorkGroupID.x) * WBVH_BUILD_WORKGROUP;
  if (start >= p.count) return;  // the whole workgroup: padding of a 2D dispatch
  const int tile_first = int(start) - int(p.radius);
  const uint tile_length = WBVH_BUILD_WORKGROUP + 2u * p.radius;
  for (uint k = gl_LocalInvocationID.x; k < tile_length; k += WBVH_BUILD_WORKGROUP) {
    const int position = tile_first + int(k);
    if (position < 0 || position >= int(p.count)) continue;
    const BinaryNode b = nodes[clusters[position]];
    tile_lo[k] = vec3(b.min_x, b.min_y, b.min_z);
    tile_hi[k] = vec3(b.max_x, b.max_y, b.max_z);
  }
  barrier();
  const uint i = start + gl_LocalInvocationID.x;
  if (i >= p.count) return;
  const uint own = uint(int(i) - tile_first);
  const vec3 lo = tile_lo[own], hi = tile_hi[own];
  const uint first = i >= p.radius ? i - p.radius : 0u;
  const uint last = min(p.count - 1u, i + p.radius);
  float best_area = 1.0 / 0.0;
  uint best = kInvalidIndex;
  for (uint j = first; j <= last; ++j) {
    if (j == i) continue;
    const uint k = uint(int(j) - tile_first);
    const float area = box_area(min(lo, tile_lo[k]), max(hi, tile_hi[k]));
    // Candidates come in increasing j, so for equal areas the first one has the
    // smaller (min(i,j), max(i,j)) pair: keep it.
    if (best == kInvalidIndex || area < best_area) {
      best_area = area;
      best = j;
    }
  }
  nearest[i] = best;
}
