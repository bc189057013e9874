#version 460
#extension GL_GOOGLE_include_directive : require
// Wide conversion, level part 2: writes each wide node (child boxes and
// references), hands internal children to the next level, and copies each
// leaf's triangles (depth-first, left first) into its contiguous range.
#include "common/build_common.glsl"

layout(std430, binding = 0) readonly buffer Level { uvec2 level[]; };
layout(std430, binding = 1) readonly buffer Nodes { BinaryNode nodes[]; };
layout(std430, binding = 2) readonly buffer Collapsible { uint collapsible[]; };
layout(std430, binding = 3) readonly buffer PrimCounts { uint prim_counts[]; };
layout(std430, binding = 4) readonly buffer Children { uint children[]; };
layout(std430, binding = 5) readonly buffer InternalOffsets { uint internal_offsets[]; };
layout(std430, binding = 6) readonly buffer TriangleOffsets { uint triangle_offsets[]; };
layout(std430, binding = 7) writeonly buffer NextLevel { uvec2 next_level[]; };
layout(std430, binding = 8) writeonly buffer WideNodes { uint wide[]; };
layout(std430, binding = 9) readonly buffer Triangles { Triangle triangles[]; };
layout(std430, binding = 10) writeonly buffer OutTriangles { Triangle out_triangles[]; };
layout(std430, binding = 11) writeonly buffer OutIds { uint out_ids[]; };
layout(push_constant) uniform Push { WidenParams p; };

bool openable(uint n) { return n >= p.leaf_count && collapsible[n] == 0u; }

// Copies the triangles below binary node `root` (at most kMaxLeafSize) to
// out_triangles[first...], depth-first, left before right.
void write_leaf(uint root, uint first) {
  uint stack[kMaxLeafSize];
  uint top = 0u;
  stack[top++] = root;
  while (top > 0u) {
    const uint n = stack[--top];
    if (n < p.leaf_count) {
      const uint t = nodes[n].left;
      out_triangles[first] = triangles[t];
      out_ids[first] = t;
      ++first;
    } else {
      stack[top++] = nodes[n].right;
      stack[top++] = nodes[n].left;
    }
  }
}

void main() {
  const uint e = global_index();
  if (e >= p.entries) return;
  const uint base = level[e].y * wide_node_words(p.arity);
  uint next = internal_offsets[e], first = p.triangle_base + triangle_offsets[e];
  uint count = 0u;
  for (uint c = 0u; c < p.arity; ++c) {
    const uint word = base + kWideHeaderWords + c * kWideChildWords;
    const uint child = children[e * p.arity + c];
    if (child == kInvalidIndex) {
      for (uint k = 0u; k < kWideChildWords; ++k) wide[word + k] = 0u;
      continue;
    }
    ++count;
    const BinaryNode b = nodes[child];
    wide[word + 0u] = floatBitsToUint(b.min_x);
    wide[word + 1u] = floatBitsToUint(b.min_y);
    wide[word + 2u] = floatBitsToUint(b.min_z);
    wide[word + 3u] = floatBitsToUint(b.max_x);
    wide[word + 4u] = floatBitsToUint(b.max_y);
    wide[word + 5u] = floatBitsToUint(b.max_z);
    if (openable(child)) {
      const uint wide_index = p.next_base + next;
      next_level[next++] = uvec2(child, wide_index);
      wide[word + 6u] = wide_index;
    } else {
      const uint tris = prim_counts[child];
      wide[word + 6u] = kLeafFlag | (tris << kLeafCountShift) | first;
      write_leaf(child, first);
      first += tris;
    }
  }
  wide[base + 0u] = count;
  wide[base + 1u] = 0u;
}
