#version 460
#extension GL_GOOGLE_include_directive : require
// PLOC++: creates the merged nodes and writes the compacted cluster list.
#include "common/build_common.glsl"

layout(std430, binding = 0) readonly buffer Clusters { uint clusters[]; };
layout(std430, binding = 1) readonly buffer Nearest { uint nearest[]; };
layout(std430, binding = 2) readonly buffer CreateOffsets { uint create_offsets[]; };
layout(std430, binding = 3) readonly buffer KeepOffsets { uint keep_offsets[]; };
layout(std430, binding = 4) buffer Nodes { BinaryNode nodes[]; };
layout(std430, binding = 5) writeonly buffer NextClusters { uint next_clusters[]; };
layout(push_constant) uniform Push { PlocParams p; };

void main() {
  const uint i = global_index();
  if (i >= p.count) return;
  const uint j = nearest[i];
  const bool mutual = nearest[j] == i;
  if (mutual && i > j) return;
  uint cluster = clusters[i];
  if (mutual) {
    const BinaryNode a = nodes[cluster], b = nodes[clusters[j]];
    const uint node = p.next_node + create_offsets[i];
    nodes[node] = BinaryNode(min(a.min_x, b.min_x), min(a.min_y, b.min_y), min(a.min_z, b.min_z), cluster,
                             max(a.max_x, b.max_x), max(a.max_y, b.max_y), max(a.max_z, b.max_z), clusters[j]);
    cluster = node;
  }
  next_clusters[keep_offsets[i]] = cluster;
}
