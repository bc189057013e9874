#pragma once
#include <vulkan/vulkan.h>

#include <cstdint>
#include <cstring>
#include <span>
#include <string>
#include <vector>

#include "device/context.h"

namespace wbvh {

// A storage buffer in device-local memory, mapped when that memory is also
// host visible (CPU drivers, resizable BAR); otherwise transfers go through a
// staging buffer. Every buffer has a name used in error messages.
class Buffer {
 public:
  // `extra_usage`: usages beyond a storage buffer's (the driver's
  // acceleration structures and their build inputs).
  Buffer(const Context& context, VkDeviceSize bytes, std::string name, VkBufferUsageFlags extra_usage = 0);
  ~Buffer();
  Buffer(Buffer&& other) noexcept;
  Buffer(const Buffer&) = delete;
  Buffer& operator=(const Buffer&) = delete;
  Buffer& operator=(Buffer&&) = delete;

  VkBuffer handle() const { return buffer_; }
  VkDeviceSize bytes() const { return bytes_; }
  const std::string& name() const { return name_; }
  // GPU virtual address, for shaders that read through buffer references;
  // 0 when the device lacks bufferDeviceAddress.
  VkDeviceAddress address() const;

  void upload(const void* data, VkDeviceSize bytes, VkDeviceSize offset = 0);
  void download(void* data, VkDeviceSize bytes, VkDeviceSize offset = 0) const;
  template <class T>
  void upload(std::span<const T> values) { upload(values.data(), values.size_bytes()); }
  template <class T>
  std::vector<T> download_vector(std::size_t count) const {
    std::vector<T> values(count);
    download(values.data(), count * sizeof(T));
    return values;
  }

 private:
  void staged_copy(bool to_device, void* host, VkDeviceSize bytes, VkDeviceSize offset) const;

  const Context* context_;
  VkBuffer buffer_ = VK_NULL_HANDLE;
  VkDeviceMemory memory_ = VK_NULL_HANDLE;
  VkDeviceSize bytes_ = 0;
  void* mapped_ = nullptr;
  std::string name_;
};

}  // namespace wbvh
