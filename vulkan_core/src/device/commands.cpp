#include "device/commands.h"

#include <vector>

#include "common/error.h"
#include "device/vk_check.h"

namespace wbvh {

Commands::Commands(const Context& context) : context_(context) {
  VkCommandBufferAllocateInfo info{VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO};
  info.commandPool = context.command_pool();
  info.level = VK_COMMAND_BUFFER_LEVEL_PRIMARY;
  info.commandBufferCount = 1;
  vk_check(vkAllocateCommandBuffers(context.device(), &info, &buffer_), "allocating a command buffer");
  VkFenceCreateInfo fence_info{VK_STRUCTURE_TYPE_FENCE_CREATE_INFO};
  vk_check(vkCreateFence(context.device(), &fence_info, nullptr, &fence_), "creating a fence");
  begin();
}

Commands::~Commands() {
  vkDestroyFence(context_.device(), fence_, nullptr);
  vkFreeCommandBuffers(context_.device(), context_.command_pool(), 1, &buffer_);
}

void Commands::begin() {
  VkCommandBufferBeginInfo info{VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO};
  info.flags = VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT;
  vk_check(vkBeginCommandBuffer(buffer_, &info), "beginning a command buffer");
}

void Commands::bind(const Pipeline& pipeline, std::initializer_list<const Buffer*> buffers, const void* push,
                    std::uint32_t push_bytes) {
  if (buffers.size() != pipeline.desc.buffer_count || push_bytes != pipeline.desc.push_constant_bytes)
    throw Error("internal: dispatch of '" + pipeline.desc.shader + "' with " + std::to_string(buffers.size()) +
                " buffers / " + std::to_string(push_bytes) + " push bytes, pipeline expects " +
                std::to_string(pipeline.desc.buffer_count) + " / " +
                std::to_string(pipeline.desc.push_constant_bytes));
  vkCmdBindPipeline(buffer_, VK_PIPELINE_BIND_POINT_COMPUTE, pipeline.pipeline);
  std::vector<VkDescriptorBufferInfo> infos;
  std::vector<VkWriteDescriptorSet> writes;
  infos.reserve(buffers.size());
  for (const Buffer* b : buffers) infos.push_back({b->handle(), 0, VK_WHOLE_SIZE});
  for (std::uint32_t i = 0; i < infos.size(); ++i) {
    VkWriteDescriptorSet w{VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET};
    w.dstBinding = i;
    w.descriptorCount = 1;
    w.descriptorType = VK_DESCRIPTOR_TYPE_STORAGE_BUFFER;
    w.pBufferInfo = &infos[i];
    writes.push_back(w);
  }
  if (!writes.empty())
    context_.push_descriptor_set()(buffer_, VK_PIPELINE_BIND_POINT_COMPUTE, pipeline.layout, 0,
                                   static_cast<std::uint32_t>(writes.size()), writes.data());
  if (push_bytes) vkCmdPushConstants(buffer_, pipeline.layout, VK_SHADER_STAGE_COMPUTE_BIT, 0, push_bytes, push);
}

void Commands::dispatch_bytes(const Pipeline& pipeline, std::initializer_list<const Buffer*> buffers,
                              const void* push, std::uint32_t push_bytes, std::uint32_t groups_x,
                              std::uint32_t groups_y, std::uint32_t groups_z) {
  const auto& limits = context_.properties().limits;
  if (groups_x > limits.maxComputeWorkGroupCount[0] || groups_y > limits.maxComputeWorkGroupCount[1] ||
      groups_z > limits.maxComputeWorkGroupCount[2])
    throw Error("internal: dispatch of '" + pipeline.desc.shader + "' exceeds maxComputeWorkGroupCount (" +
                std::to_string(groups_x) + "x" + std::to_string(groups_y) + "x" + std::to_string(groups_z) + ")");
  if (groups_x == 0 || groups_y == 0 || groups_z == 0) return;
  bind(pipeline, buffers, push, push_bytes);
  ++context_.activity().dispatches;
  vkCmdDispatch(buffer_, groups_x, groups_y, groups_z);
}

void Commands::dispatch_indirect(const Pipeline& pipeline, std::initializer_list<const Buffer*> buffers,
                                 const void* push, std::uint32_t push_bytes, const Buffer& args,
                                 VkDeviceSize offset) {
  bind(pipeline, buffers, push, push_bytes);
  ++context_.activity().dispatches;
  vkCmdDispatchIndirect(buffer_, args.handle(), offset);
}

void Commands::barrier() {
  VkMemoryBarrier b{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
  b.srcAccessMask = VK_ACCESS_SHADER_WRITE_BIT | VK_ACCESS_TRANSFER_WRITE_BIT;
  b.dstAccessMask = VK_ACCESS_SHADER_READ_BIT | VK_ACCESS_SHADER_WRITE_BIT | VK_ACCESS_TRANSFER_READ_BIT |
                    VK_ACCESS_TRANSFER_WRITE_BIT | VK_ACCESS_INDIRECT_COMMAND_READ_BIT;
  const VkPipelineStageFlags stages = VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT | VK_PIPELINE_STAGE_TRANSFER_BIT;
  vkCmdPipelineBarrier(buffer_, stages, stages | VK_PIPELINE_STAGE_DRAW_INDIRECT_BIT, 0, 1, &b, 0, nullptr, 0,
                       nullptr);
}

void Commands::fill(const Buffer& buffer, std::uint32_t value) {
  vkCmdFillBuffer(buffer_, buffer.handle(), 0, VK_WHOLE_SIZE, value);
}

void Commands::copy(const Buffer& src, const Buffer& dst, VkDeviceSize bytes, VkDeviceSize src_offset,
                    VkDeviceSize dst_offset) {
  if (bytes == 0) return;
  VkBufferCopy region{src_offset, dst_offset, bytes};
  vkCmdCopyBuffer(buffer_, src.handle(), dst.handle(), 1, &region);
}

void Commands::reset_queries(VkQueryPool pool, std::uint32_t first, std::uint32_t count) {
  vkCmdResetQueryPool(buffer_, pool, first, count);
}

void Commands::timestamp(VkQueryPool pool, std::uint32_t index) {
  vkCmdWriteTimestamp(buffer_, VK_PIPELINE_STAGE_BOTTOM_OF_PIPE_BIT, pool, index);
}

void Commands::submit_and_wait(const std::string& label) {
  vk_check(vkEndCommandBuffer(buffer_), "ending the command buffer for " + label);
  VkSubmitInfo submit{VK_STRUCTURE_TYPE_SUBMIT_INFO};
  submit.commandBufferCount = 1;
  submit.pCommandBuffers = &buffer_;
  vk_check(vkQueueSubmit(context_.queue(), 1, &submit, fence_), "submitting " + label);
  context_.wait(fence_, label);
  vk_check(vkResetFences(context_.device(), 1, &fence_), "resetting a fence");
  vk_check(vkResetCommandBuffer(buffer_, 0), "resetting a command buffer");
  begin();
}

}  // namespace wbvh
