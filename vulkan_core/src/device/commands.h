#pragma once
#include <vulkan/vulkan.h>

#include <cstdint>
#include <initializer_list>
#include <string>

#include "device/buffer.h"
#include "device/context.h"
#include "device/pipeline.h"

namespace wbvh {

// One primary command buffer and its fence: record dispatches, then
// submit_and_wait() (bounded by the context's fence timeout). Reusable.
class Commands {
 public:
  explicit Commands(const Context& context);
  ~Commands();
  Commands(const Commands&) = delete;
  Commands& operator=(const Commands&) = delete;

  VkCommandBuffer handle() const { return buffer_; }

  // Binds `buffers` to bindings 0..n-1, sets the push constants and
  // dispatches groups_x * groups_y * groups_z workgroups.
  template <class Push>
  void dispatch(const Pipeline& pipeline, std::initializer_list<const Buffer*> buffers, const Push& push,
                std::uint32_t groups_x, std::uint32_t groups_y = 1, std::uint32_t groups_z = 1) {
    dispatch_bytes(pipeline, buffers, &push, sizeof(Push), groups_x, groups_y, groups_z);
  }
  void dispatch(const Pipeline& pipeline, std::initializer_list<const Buffer*> buffers, std::uint32_t groups_x,
                std::uint32_t groups_y = 1, std::uint32_t groups_z = 1) {
    dispatch_bytes(pipeline, buffers, nullptr, 0, groups_x, groups_y, groups_z);
  }
  // Same, with the workgroup count read from `args` (3 uints at `offset`).
  void dispatch_indirect(const Pipeline& pipeline, std::initializer_list<const Buffer*> buffers, const void* push,
                         std::uint32_t push_bytes, const Buffer& args, VkDeviceSize offset = 0);

  // Makes earlier shader and transfer writes visible to later shaders and transfers.
  void barrier();
  void fill(const Buffer& buffer, std::uint32_t value);
  void copy(const Buffer& src, const Buffer& dst, VkDeviceSize bytes, VkDeviceSize src_offset = 0,
            VkDeviceSize dst_offset = 0);
  void reset_queries(VkQueryPool pool, std::uint32_t first, std::uint32_t count);
  void timestamp(VkQueryPool pool, std::uint32_t index);

  // Submits what was recorded, waits (label names it in a timeout error),
  // and starts a fresh recording.
  void submit_and_wait(const std::string& label);

 private:
  void dispatch_bytes(const Pipeline& pipeline, std::initializer_list<const Buffer*> buffers, const void* push,
                      std::uint32_t push_bytes, std::uint32_t groups_x, std::uint32_t groups_y,
                      std::uint32_t groups_z);
  void bind(const Pipeline& pipeline, std::initializer_list<const Buffer*> buffers, const void* push,
            std::uint32_t push_bytes);
  void begin();

  const Context& context_;
  VkCommandBuffer buffer_ = VK_NULL_HANDLE;
  VkFence fence_ = VK_NULL_HANDLE;
};

}  // namespace wbvh
