#include "nodes/quantize.h"

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>

#include "common/error.h"

namespace wbvh {
namespace {

constexpr std::uint32_t kMaxQ = 255;
constexpr std::uint32_t kExponentBias = 127;

std::uint8_t box_byte(std::span<const std::uint32_t> box_words, std::uint32_t byte) {
  return static_cast<std::uint8_t>(box_words[byte / 4] >> (gpu::kQuantizedByteShift * (byte % 4)));
}

// Grid coordinates of [lo, hi] on one axis whose decoded planes contain it,
// or false when 255 steps of `step` do not reach. The floor and ceil are
// exact unless the offset from the origin rounds in double (exponents more
// than 29 apart); the loops then step outwards until the decode contains it.
bool quantize_interval(float lo, float hi, float origin, float step, std::uint32_t& q_lo, std::uint32_t& q_hi) {
  const double scaled_lo = std::floor((double(lo) - origin) / step), scaled_hi = std::ceil((double(hi) - origin) / step);
  if (scaled_hi > kMaxQ) return false;
  q_lo = static_cast<std::uint32_t>(std::max(0.0, scaled_lo));
  q_hi = static_cast<std::uint32_t>(std::max(0.0, scaled_hi));
  while (q_lo > 0 && decode(q_lo, step, origin) > lo) --q_lo;  // q_lo = 0 decodes to origin <= lo
  while (decode(q_hi, step, origin) < hi) {
    if (q_hi == kMaxQ) return false;
    ++q_hi;
  }
  return true;
}

}  // namespace

float step_of(std::uint32_t biased) { return std::bit_cast<float>(biased << gpu::kFloatExponentShift); }
float decode(std::uint32_t q, float step, float origin) { return std::fma(static_cast<float>(q), step, origin); }

QuantizedAxis quantize_axis(std::span<const float> lo, std::span<const float> hi, float origin, float top,
                            std::uint32_t node) {
  // The smallest step with 255 steps covering the node, then larger ones
  // until every child's decoded planes contain it.
  const double extent = double(top) - origin;
  QuantizedAxis axis;
  std::uint32_t& e = axis.exponent;
  e = extent > 0 ? static_cast<std::uint32_t>(std::clamp(std::ilogb(extent / kMaxQ) + int(kExponentBias), 1, 254)) : 1;
  while (e < 254 && double(kMaxQ) * step_of(e) < extent) ++e;
  for (;; ++e) {
    if (e > 254) throw Error("quantize: node " + std::to_string(node) + " spans more than float range");
    bool fits = true;
    for (std::size_t c = 0; c < lo.size() && fits; ++c)
      fits = quantize_interval(lo[c], hi[c], origin, step_of(e), axis.lo[c], axis.hi[c]);
    if (fits) return axis;
  }
}

std::vector<std::uint32_t> quantize_nodes(const WideBvh& bvh) {
  const std::uint32_t k = bvh.arity, words = gpu::quantized_node_words(k);
  std::vector<std::uint32_t> out(std::size_t{bvh.node_count} * words, 0u);
  for (std::uint32_t n = 0; n < bvh.node_count; ++n) {
    std::uint32_t* q = &out[std::size_t{n} * words];
    const std::uint32_t count = bvh.child_count(n);
    std::array<gpu::Aabb, 8> boxes{};
    for (std::uint32_t c = 0; c < count; ++c) boxes[c] = bvh.child_box(n, c);
    // Plane i of child c: min x y z, then max x y z.
    auto plane = [&](std::uint32_t c, std::uint32_t i) { return (&boxes[c].min_x)[i]; };
    std::array<float, 3> origin{}, top{};
    for (std::uint32_t a = 0; a < 3; ++a) {
      origin[a] = plane(0, a);
      top[a] = plane(0, 3 + a);
      for (std::uint32_t c = 1; c < count; ++c) {
        origin[a] = std::min(origin[a], plane(c, a));
        top[a] = std::max(top[a], plane(c, 3 + a));
      }
    }
    std::uint32_t info = count << gpu::kQuantizedCountShift;
    for (std::uint32_t a = 0; a < 3; ++a) {
      std::array<float, 8> lo{}, hi{};
      for (std::uint32_t c = 0; c < count; ++c) lo[c] = plane(c, a), hi[c] = plane(c, 3 + a);
      const QuantizedAxis axis =
          quantize_axis(std::span(lo).first(count), std::span(hi).first(count), origin[a], top[a], n);
      info |= axis.exponent << (gpu::kQuantizedExponentShift * a);
      for (std::uint32_t c = 0; c < count; ++c) {
        const std::uint32_t lo_byte = gpu::kQuantizedChildBytes * c + a, hi_byte = lo_byte + 3;  // lo x y z, hi x y z
        q[gpu::kQuantizedHeaderWords + lo_byte / 4] |= axis.lo[c] << (gpu::kQuantizedByteShift * (lo_byte % 4));
        q[gpu::kQuantizedHeaderWords + hi_byte / 4] |= axis.hi[c] << (gpu::kQuantizedByteShift * (hi_byte % 4));
      }
      q[gpu::kQuantizedOriginWord + a] = std::bit_cast<std::uint32_t>(origin[a]);
    }
    q[gpu::kQuantizedInfoWord] = info;
    for (std::uint32_t c = 0; c < k; ++c) q[gpu::quantized_ref_word(k) + c] = bvh.child_ref(n, c);
  }
  return out;
}

gpu::Aabb decode_quantized_box(std::span<const std::uint32_t> words, std::uint32_t arity, std::uint32_t node,
                               std::uint32_t child) {
  const auto q = words.subspan(std::size_t{node} * gpu::quantized_node_words(arity));
  const auto boxes = q.subspan(gpu::kQuantizedHeaderWords, gpu::quantized_box_words(arity));
  std::array<float, 6> planes{};
  for (std::uint32_t i = 0; i < 6; ++i) {
    const std::uint32_t a = i % 3;
    const float origin = std::bit_cast<float>(q[gpu::kQuantizedOriginWord + a]);
    const std::uint32_t exponent =
        (q[gpu::kQuantizedInfoWord] >> (gpu::kQuantizedExponentShift * a)) & gpu::kQuantizedExponentMask;
    planes[i] = decode(box_byte(boxes, gpu::kQuantizedChildBytes * child + i), step_of(exponent), origin);
  }
  return {planes[0], planes[1], planes[2], planes[3], planes[4], planes[5]};
}

}  // namespace wbvh
