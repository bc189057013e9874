#include "device/buffer.h"

#include <utility>

#include "common/error.h"
#include "device/commands.h"
#include "device/vk_check.h"

namespace wbvh {
namespace {

struct RawBuffer {
  VkBuffer buffer = VK_NULL_HANDLE;
  VkDeviceMemory memory = VK_NULL_HANDLE;
  void* mapped = nullptr;
};

RawBuffer allocate(const Context& context, VkDeviceSize bytes, VkBufferUsageFlags extra_usage,
                   VkMemoryPropertyFlags required, VkMemoryPropertyFlags preferred, const std::string& name) {
  RawBuffer raw;
  VkBufferCreateInfo info{VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO};
  info.size = bytes == 0 ? 4 : bytes;  // zero-sized buffers are invalid; keep a word
  info.usage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | VK_BUFFER_USAGE_TRANSFER_SRC_BIT |
               VK_BUFFER_USAGE_TRANSFER_DST_BIT | VK_BUFFER_USAGE_INDIRECT_BUFFER_BIT | extra_usage;
  if (context.capabilities().buffer_device_address) info.usage |= VK_BUFFER_USAGE_SHADER_DEVICE_ADDRESS_BIT;
  info.sharingMode = VK_SHARING_MODE_EXCLUSIVE;
  vk_check(vkCreateBuffer(context.device(), &info, nullptr, &raw.buffer), "creating buffer '" + name + "'");
  VkMemoryRequirements req;
  vkGetBufferMemoryRequirements(context.device(), raw.buffer, &req);
  VkMemoryAllocateInfo alloc{VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_INFO};
  alloc.allocationSize = req.size;
  alloc.memoryTypeIndex = context.find_memory_type(req.memoryTypeBits, required, preferred);
  VkMemoryAllocateFlagsInfo flags_info{VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_FLAGS_INFO};
  flags_info.flags = VK_MEMORY_ALLOCATE_DEVICE_ADDRESS_BIT;
  if (context.capabilities().buffer_device_address) alloc.pNext = &flags_info;
  vk_check(vkAllocateMemory(context.device(), &alloc, nullptr, &raw.memory),
           "allocating " + std::to_string(req.size) + " bytes for buffer '" + name + "'");
  vk_check(vkBindBufferMemory(context.device(), raw.buffer, raw.memory, 0), "binding buffer '" + name + "'");
  VkPhysicalDeviceMemoryProperties mem;
  vkGetPhysicalDeviceMemoryProperties(context.physical_device(), &mem);
  const VkMemoryPropertyFlags flags = mem.memoryTypes[alloc.memoryTypeIndex].propertyFlags;
  if ((flags & VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT) && (flags & VK_MEMORY_PROPERTY_HOST_COHERENT_BIT))
    vk_check(vkMapMemory(context.device(), raw.memory, 0, VK_WHOLE_SIZE, 0, &raw.mapped),
             "mapping buffer '" + name + "'");
  return raw;
}

}  // namespace

Buffer::Buffer(const Context& context, VkDeviceSize bytes, std::string name, VkBufferUsageFlags extra_usage)
    : context_(&context), bytes_(bytes), name_(std::move(name)) {
  const RawBuffer raw = allocate(context, bytes, extra_usage, VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT, 0, name_);
  buffer_ = raw.buffer;
  memory_ = raw.memory;
  mapped_ = raw.mapped;
}

Buffer::Buffer(Buffer&& other) noexcept
    : context_(other.context_), buffer_(std::exchange(other.buffer_, VK_NULL_HANDLE)),
      memory_(std::exchange(other.memory_, VK_NULL_HANDLE)), bytes_(other.bytes_),
      mapped_(std::exchange(other.mapped_, nullptr)), name_(std::move(other.name_)) {}

Buffer::~Buffer() {
  if (buffer_) vkDestroyBuffer(context_->device(), buffer_, nullptr);
  if (memory_) vkFreeMemory(context_->device(), memory_, nullptr);
}

VkDeviceAddress Buffer::address() const {
  if (!context_->capabilities().buffer_device_address) return 0;
  VkBufferDeviceAddressInfo info{VK_STRUCTURE_TYPE_BUFFER_DEVICE_ADDRESS_INFO};
  info.buffer = buffer_;
  return vkGetBufferDeviceAddress(context_->device(), &info);
}

void Buffer::upload(const void* data, VkDeviceSize bytes, VkDeviceSize offset) {
  if (offset + bytes > bytes_) throw Error("upload of " + std::to_string(bytes) + " bytes overflows buffer '" + name_ + "'");
  if (bytes == 0) return;
  if (mapped_) {
    std::memcpy(static_cast<char*>(mapped_) + offset, data, bytes);
    return;
  }
  staged_copy(true, const_cast<void*>(data), bytes, offset);
}

void Buffer::download(void* data, VkDeviceSize bytes, VkDeviceSize offset) const {
  if (offset + bytes > bytes_) throw Error("download of " + std::to_string(bytes) + " bytes overflows buffer '" + name_ + "'");
  if (bytes == 0) return;
  ++context_->activity().readbacks;
  if (mapped_) {
    std::memcpy(data, static_cast<const char*>(mapped_) + offset, bytes);
    return;
  }
  staged_copy(false, data, bytes, offset);
}

void Buffer::staged_copy(bool to_device, void* host, VkDeviceSize bytes, VkDeviceSize offset) const {
  const RawBuffer staging =
      allocate(*context_, bytes, 0, VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT | VK_MEMORY_PROPERTY_HOST_COHERENT_BIT,
               VK_MEMORY_PROPERTY_HOST_CACHED_BIT, name_ + " (staging)");
  if (to_device) std::memcpy(staging.mapped, host, bytes);
  Commands commands(*context_);
  VkBufferCopy region{to_device ? 0 : offset, to_device ? offset : 0, bytes};
  vkCmdCopyBuffer(commands.handle(), to_device ? staging.buffer : buffer_, to_device ? buffer_ : staging.buffer, 1,
                  &region);
  commands.submit_and_wait(std::string(to_device ? "upload to '" : "download from '") + name_ + "'");
  if (!to_device) std::memcpy(host, staging.mapped, bytes);
  vkDestroyBuffer(context_->device(), staging.buffer, nullptr);
  vkFreeMemory(context_->device(), staging.memory, nullptr);
}

}  // namespace wbvh
