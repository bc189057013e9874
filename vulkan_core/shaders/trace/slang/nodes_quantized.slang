// Node decoding, quantized layout, in Slang: the twin of
// trace/nodes_quantized.glsl (child boxes as 8-bit offsets on a per-axis
// power-of-two grid, layout.h).
__exported import intersect;
__exported import child_order;

// Entry distances and references of the children of quantized node `index`
// for `ray`, as open_full returns them; each plane decodes as
// fma(q, grid, origin), the arithmetic the encoder checked containment in.
uint open_quantized<Node : IWideNode>(RayState ray, uint index, inout ChildHits hits) {
  const uint kBoxWords = quantized_box_words(Node.kChildren);
  const uint kRefWord = quantized_ref_word(Node.kChildren);
  const uint base = index * quantized_node_words(Node.kChildren);
  const float3 origin = float3(WideBvh.float_word(base + kQuantizedOriginWord),
                               WideBvh.float_word(base + kQuantizedOriginWord + 1u),
                               WideBvh.float_word(base + kQuantizedOriginWord + 2u));
  const uint info = WideBvh.word(base + kQuantizedInfoWord);
  const float3 grid = asfloat(
      (uint3(info, info >> kQuantizedExponentShift, info >> (2u * kQuantizedExponentShift)) & kQuantizedExponentMask)
      << kFloatExponentShift);
  const uint count = info >> kQuantizedCountShift;
  uint boxes[12];  // sized for 8 children
  [ForceUnroll]
  for (uint w = 0u; w < kBoxWords; ++w) boxes[w] = WideBvh.word(base + kQuantizedHeaderWords + w);
  [ForceUnroll]
  for (uint c = 0u; c < Node.kChildren; ++c) {
    uint q[kQuantizedChildBytes];  // lo x y z, hi x y z
    [ForceUnroll]
    for (uint i = 0u; i < kQuantizedChildBytes; ++i) {
      const uint byte_index = kQuantizedChildBytes * c + i;
      q[i] = (boxes[byte_index >> 2u] >> (kQuantizedByteShift * (byte_index & 3u))) & kQuantizedByteMask;
    }
    hits.ref[c] = WideBvh.word(base + kRefWord + c);
    const float3 lo = fma(float3(q[0], q[1], q[2]), grid, origin), hi = fma(float3(q[3], q[4], q[5]), grid, origin);
    const float e = ray.box_entry(lo, hi);
    hits.entry[c] = c < count ? e : kInfinity;
  }
  return count;
}
