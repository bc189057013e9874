#include "device/timestamps.h"

#include "device/vk_check.h"

namespace wbvh {

Timestamps::Timestamps(const Context& context, std::uint32_t count) : context_(context), count_(count) {
  VkQueryPoolCreateInfo info{VK_STRUCTURE_TYPE_QUERY_POOL_CREATE_INFO};
  info.queryType = VK_QUERY_TYPE_TIMESTAMP;
  info.queryCount = count;
  vk_check(vkCreateQueryPool(context.device(), &info, nullptr, &pool_), "creating a timestamp query pool");
}

Timestamps::~Timestamps() { vkDestroyQueryPool(context_.device(), pool_, nullptr); }

std::vector<std::uint64_t> Timestamps::read() const {
  std::vector<std::uint64_t> ticks(count_);
  vk_check(vkGetQueryPoolResults(context_.device(), pool_, 0, count_, ticks.size() * sizeof(std::uint64_t),
                                 ticks.data(), sizeof(std::uint64_t),
                                 VK_QUERY_RESULT_64_BIT | VK_QUERY_RESULT_WAIT_BIT),
           "reading timestamps");
  return ticks;
}

double Timestamps::elapsed_ms(const std::vector<std::uint64_t>& ticks, std::uint32_t from, std::uint32_t to) const {
  const std::uint32_t bits = context_.capabilities().timestamp_valid_bits;
  const std::uint64_t mask = bits >= 64 ? ~0ull : ((1ull << bits) - 1);
  const std::uint64_t delta = (ticks[to] - ticks[from]) & mask;
  return static_cast<double>(delta) * context_.capabilities().timestamp_period_ns * 1e-6;
}

}  // namespace wbvh
