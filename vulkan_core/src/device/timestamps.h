#pragma once
#include <vulkan/vulkan.h>

#include <cstdint>
#include <vector>

#include "device/commands.h"
#include "device/context.h"

namespace wbvh {

// A pool of device timestamps; read back as milliseconds between pairs.
class Timestamps {
 public:
  Timestamps(const Context& context, std::uint32_t count);
  ~Timestamps();
  Timestamps(const Timestamps&) = delete;
  Timestamps& operator=(const Timestamps&) = delete;

  VkQueryPool pool() const { return pool_; }
  std::uint32_t count() const { return count_; }
  void reset(Commands& commands) { commands.reset_queries(pool_, 0, count_); }
  void write(Commands& commands, std::uint32_t index) { commands.timestamp(pool_, index); }
  // Raw ticks of queries [0, count) after the commands writing them finished.
  std::vector<std::uint64_t> read() const;
  // Milliseconds from query `from` to query `to`, wrap-around safe.
  double elapsed_ms(const std::vector<std::uint64_t>& ticks, std::uint32_t from, std::uint32_t to) const;

 private:
  const Context& context_;
  VkQueryPool pool_ = VK_NULL_HANDLE;
  std::uint32_t count_;
};

}  // namespace wbvh
