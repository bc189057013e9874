#version 460
#extension GL_GOOGLE_include_directive : require
// PLOC++: nearest neighbour of every cluster within the radius (smallest
// merged area; ties by better_pair). The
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

// The strict order of candidate pairs (build/README.md, PLOC++ step 1): at
// equal area, closer positions first, then pairs whose lower position is
// even, then the lower position. Runs of identical boxes pair up as
// (0,1), (2,3), ... instead of merging one pair per iteration.
uint self_position;
bool better_pair(float area, uint j, float best_area, uint best_j) {
  if (area != best_area) return area < best_area;
  const uint lo = min(self_position, j), best_lo = min(self_position, best_j);
  const uint d = max(self_position, j) - lo, best_d = max(self_position, best_j) - best_lo;
  if (d != best_d) return d < best_d;
  if ((lo & 1u) != (best_lo & 1u)) return (lo & 1u) == 0u;
  return lo < best_lo;
}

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
  self_position = i;
  const uint own = uint(int(i) - tile_first);
  const vec3 lo = tile_lo[own], hi = tile_hi[own];
  float best_area = 1.0 / 0.0;
  uint best = kInvalidIndex;
  for (int k = -int(p.radius); k <= int(p.radius); ++k) {
    const int j = int(i) + k;
    if (k == 0 || j < 0 || j >= int(p.count)) continue;
    const uint t = uint(int(own) + k);
    const float area = box_area(min(lo, tile_lo[t]), max(hi, tile_hi[t]));
    if (best == kInvalidIndex || better_pair(area, uint(j), best_area, best)) {
      best_area = area;
      best = uint(j);
    }
  }
  nearest[i] = best;
}
