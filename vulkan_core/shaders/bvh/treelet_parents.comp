#version 460
#extension GL_GOOGLE_include_directive : require
// The parent of every node of the finished PLOC++ tree, for treelet.comp's
// bottom-up walks, and where those start (treelet.comp, main): an invocation
// per internal node, before any treelet changes the tree.
#include "bvh/common.glsl"
#include "bvh/treelet.glsl"

layout(std430, binding = 0) readonly buffer Nodes { uvec4 nodes[]; };
layout(std430, binding = 1) writeonly buffer Parents { uint parents[]; };
layout(std430, binding = 2) readonly buffer Globals { uint g[]; };
layout(std430, binding = 3) readonly buffer Collapse { uvec2 collapse[]; };
layout(std430, binding = 4) buffer Starts { uint starts[]; };  // [0]: count, zeroed
layout(push_constant) uniform Push { TreeletParams p; };

void main() {
  if (!ploc_finished(g[WBVH_PG_PLOC_ITERATIONS], g[WBVH_PG_PLOC_COUNT], g[WBVH_PG_PLOC_COUNT + 1u])) return;
  const uint i = global_index();
  if (i + 1u >= p.leaf_count) return;
  const uint node = p.leaf_count + i;
  const uint children[2] = uint[2](nodes[2u * node].w, nodes[2u * node + 1u].w);
  const uint least = treelet_least_triangles(p.min_triangles);
  const bool big = triangles_below(collapse[node]) >= least;
  for (uint c = 0u; c < 2u; ++c) {
    parents[children[c]] = node;
    if (big && triangles_below(collapse[children[c]]) < least) starts[1u + atomicAdd(starts[0], 1u)] = children[c];
  }
}
