// Node decoding, quantized layout (layout.h): child boxes as 8-bit offsets on
// a per-axis power-of-two grid anchored at the node's lower corner.
#ifndef WBVH_TRACE_NODES_QUANTIZED_GLSL
#define WBVH_TRACE_NODES_QUANTIZED_GLSL

#include "trace/intersect.glsl"

// The quantized layout's sizes (layout.h), as specialization-constant expressions.
const uint kQuantizedBoxWords = WBVH_QUANTIZED_BOX_WORDS(ARITY);
const uint kQuantizedNodeWords = WBVH_QUANTIZED_NODE_WORDS(ARITY);

// Entry distances and references of the children of quantized node
// `node_index`, as open_full (nodes_full.glsl) returns them: its 40 to 96
// bytes are read at once, in word pairs (the header is pairs 0 and 1: origin
// x y, then origin z and the info word), and each plane decodes as
// fma(q, step, origin), the arithmetic the encoder checked containment in.
void open_quantized(uint node_index, out float entry[8], out uint ref[8]) {
  const uint first_pair = node_index * (kQuantizedNodeWords / 2u);
  const uvec2 h0 = node_pair(first_pair), h1 = node_pair(first_pair + 1u);
  const vec3 origin = uintBitsToFloat(uvec3(h0, h1.x));
  const uint info = h1.y;
  const vec3 grid = uintBitsToFloat(
      (uvec3(info, info >> kQuantizedExponentShift, info >> (2u * kQuantizedExponentShift)) & kQuantizedExponentMask)
      << kFloatExponentShift);
  uint boxes[12];  // sized for ARITY 8
  [[unroll]] for (uint p = 0u; p < kQuantizedBoxWords / 2u; ++p) {
    const uvec2 pair = node_pair(first_pair + kQuantizedHeaderWords / 2u + p);
    boxes[2u * p] = pair.x;
    boxes[2u * p + 1u] = pair.y;
  }
  [[unroll]] for (uint p = 0u; p < ARITY / 2u; ++p) {
    const uvec2 pair = node_pair(first_pair + kQuantizedHeaderWords / 2u + kQuantizedBoxWords / 2u + p);
    ref[2u * p] = pair.x;
    ref[2u * p + 1u] = pair.y;
  }
  [[unroll]] for (uint c = 0u; c < ARITY; ++c) {
    uint q[kQuantizedChildBytes];  // lo x y z, hi x y z
    [[unroll]] for (uint i = 0u; i < kQuantizedChildBytes; ++i) {
      const uint byte_index = kQuantizedChildBytes * c + i;
      q[i] = (boxes[byte_index >> 2u] >> (kQuantizedByteShift * (byte_index & 3u))) & kQuantizedByteMask;
    }
    const vec3 lo = fma(vec3(q[0], q[1], q[2]), grid, origin), hi = fma(vec3(q[3], q[4], q[5]), grid, origin);
    entry[c] = ref[c] != 0u ? box_entry(lo, hi) : kInfinity;
  }
}

#endif
