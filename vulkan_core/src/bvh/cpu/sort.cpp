#include <array>
#include <utility>

#include "bvh/cpu/reference.h"

namespace wbvh::cpu {

// LSD radix sort with 8-bit digits, one stable scatter per digit, as the
// device does it; a stable sort's output is unique, so it matches the device
// whatever the device's pass structure.
SortResult sort_by_code(std::span<const std::uint32_t> codes) {
  const std::size_t n = codes.size();
  std::vector<std::uint32_t> keys(codes.begin(), codes.end());
  std::vector<std::uint32_t> order(n);
  for (std::size_t i = 0; i < n; ++i) order[i] = static_cast<std::uint32_t>(i);
  std::vector<std::uint32_t> keys_out(n);
  std::vector<std::uint32_t> order_out(n);

  for (std::uint32_t shift = 0; shift < 32; shift += 8) {
    std::array<std::size_t, 256> offset{};
    for (std::uint32_t k : keys) ++offset[(k >> shift) & 0xFFu];
    std::size_t sum = 0;
    for (std::size_t& o : offset) sum += std::exchange(o, sum);
    for (std::size_t i = 0; i < n; ++i) {
      const std::size_t dst = offset[(keys[i] >> shift) & 0xFFu]++;
      keys_out[dst] = keys[i];
      order_out[dst] = order[i];
    }
    keys.swap(keys_out);
    order.swap(order_out);
  }
  return SortResult{std::move(order)};
}

}  // namespace wbvh::cpu
