#version 460
#extension GL_GOOGLE_include_directive : require
// PLOC++ steps 2-4 for one stripe: the stripe's part of the next cluster
// list, and the pair of clusters each new node merges (the nodes
// themselves are made densely by ploc_merge.comp). The stripe's first new
// node is next_node + the creators before it; its first list position is
// s minus the positions removed before it, which are the creators before
// it less the pairs crossing into it (their lower ends all lie in the
// previous stripe, which is at least the radius long).
#define WBVH_WORKGROUP WBVH_STRIPE_WORKGROUP
#include "bvh/common.glsl"

layout(std430, binding = 0) readonly buffer Clusters { uint clusters[]; };
layout(std430, binding = 1) readonly buffer Nearest { uint nearest[]; };
layout(std430, binding = 2) readonly buffer CreatorOffsets { uint creator_offsets[]; };
layout(std430, binding = 3) readonly buffer Crossing { uint crossing[]; };
layout(std430, binding = 4) writeonly buffer Merges { uvec2 merges[]; };  // (left, right) of node next_node + k
layout(std430, binding = 5) writeonly buffer NextClusters { uint next_clusters[]; };
layout(push_constant) uniform Push { PlocParams p; };

void main() {
  const uint stripe = global_index();
  const uint s = stripe * p.stripe;
  if (s >= p.count) return;
  const uint e = min(s + p.stripe, p.count);
  uint merge = creator_offsets[stripe];
  uint position = s - merge + (stripe > 0u ? crossing[stripe - 1u] : 0u);
  for (uint i = s; i < e; ++i) {
    const uint j = nearest[i];
    const bool mutual = nearest[j] == i;
    if (mutual && j < i) continue;  // removed: its partner creates the node
    uint cluster = clusters[i];
    if (mutual) {
      merges[merge] = uvec2(cluster, clusters[j]);
      cluster = p.next_node + merge++;
    }
    next_clusters[position++] = cluster;
  }
}
