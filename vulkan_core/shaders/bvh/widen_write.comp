#version 460
#extension GL_GOOGLE_include_directive : require
// Wide conversion, level part 2: the references of each wide node's
// children. Internal children get the next wide node indices and go to the
// next level; leaf children get their triangle range, whose first slot
// records the leaf's binary node for leaf_triangles.comp.
#include "bvh/common.glsl"

layout(constant_id = 0) const uint kArity = 4u;
#define kNodeWords (kWideHeaderWords + kArity * kWideChildWords)

layout(std430, binding = 0) readonly buffer Level { uvec2 level[]; };
layout(std430, binding = 1) readonly buffer Children { uvec2 children[]; };
layout(std430, binding = 2) readonly buffer InternalOffsets { uint internal_offsets[]; };
layout(std430, binding = 3) readonly buffer TriangleOffsets { uint triangle_offsets[]; };
layout(std430, binding = 4) writeonly buffer NextLevel { uvec2 next_level[]; };
layout(std430, binding = 5) writeonly buffer WideNodes { uint wide[]; };
layout(std430, binding = 6) writeonly buffer LeafRoots { uint leaf_roots[]; };
layout(push_constant) uniform Push { WidenParams p; };

void main() {
  const uint e = global_index();
  if (e >= p.entries) return;
  const uint base = level[e].y * kNodeWords;
  uint next = internal_offsets[e], first = p.triangle_base + triangle_offsets[e];
  for (uint c = 0u; c < kArity; ++c) {
    const uvec2 child = children[e * kArity + c];
    if (child.x == kInvalidIndex) continue;
    const uint ref_word = base + kWideHeaderWords + c * kWideChildWords + kChildRefWord;
    if (child.y == 0u) {
      const uint wide_index = p.next_base + next;
      next_level[next++] = uvec2(child.x, wide_index);
      wide[ref_word] = wide_index;
    } else {
      wide[ref_word] = kLeafFlag | (child.y << kLeafCountShift) | first;
      leaf_roots[first] = child.x;
      first += child.y;
    }
  }
}
