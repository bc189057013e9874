#version 460
#extension GL_GOOGLE_include_directive : require
// LBVH (Karras 2012): internal node N+i from the sorted Morton keys
// (code, position), children and parent links; boxes come bottom-up later.
#include "bvh/common.glsl"

layout(std430, binding = 0) readonly buffer Codes { uint codes[]; };  // sorted
layout(std430, binding = 1) buffer Nodes { uvec4 nodes[]; };  // boxes come later (collapse.comp)
layout(std430, binding = 2) writeonly buffer Parents { uint parents[]; };
layout(push_constant) uniform Push { CountParams p; };  // count = N

// Common prefix length of the 64-bit keys (codes[i] << 32 | i), -1 outside.
int delta(int i, int j) {
  if (j < 0 || j >= int(p.count)) return -1;
  const uint a = codes[i], b = codes[j];
  if (a != b) return 31 - findMSB(a ^ b);
  return 32 + 31 - findMSB(uint(i) ^ uint(j));
}

void main() {
  const uint gi = global_index();
  if (gi + 1u >= p.count) return;
  const int i = int(gi);
  const int d = delta(i, i + 1) - delta(i, i - 1) >= 0 ? 1 : -1;
  const int delta_min = delta(i, i - d);
  int l_max = 2;
  while (delta(i, i + l_max * d) > delta_min) l_max *= 2;
  int l = 0;
  for (int t = l_max / 2; t >= 1; t /= 2)
    if (delta(i, i + (l + t) * d) > delta_min) l += t;
  const int j = i + l * d;
  const int delta_node = delta(i, j);
  int s = 0;
  for (int t = (l + 1) / 2;; t = (t + 1) / 2) {
    if (delta(i, i + (s + t) * d) > delta_node) s += t;
    if (t <= 1) break;
  }
  const int gamma = i + s * d + min(d, 0);
  const uint n = p.count;
  const uint left = min(i, j) == gamma ? uint(gamma) : n + uint(gamma);
  const uint right = max(i, j) == gamma + 1 ? uint(gamma + 1) : n + uint(gamma + 1);
  nodes[2u * (n + gi)].w = left;
  nodes[2u * (n + gi) + 1u].w = right;
  parents[left] = n + gi;
  parents[right] = n + gi;
}
