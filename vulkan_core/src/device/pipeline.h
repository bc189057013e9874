#pragma once
#include <vulkan/vulkan.h>

#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <tuple>
#include <vector>

#include "device/context.h"

namespace wbvh {

// What makes one compute pipeline: an embedded shader (by name, see
// embedded_shaders.h), its specialization constants (constant_id 0..n-1, in
// order), the number of storage buffers it binds (bindings 0..n-1 of set 0,
// pushed per dispatch) and the size of its push-constant block.
struct PipelineDesc {
  std::string shader;
  std::vector<std::uint32_t> specialization;
  std::uint32_t buffer_count = 0;
  std::uint32_t push_constant_bytes = 0;
  std::uint32_t required_subgroup_size = 0;  // 0 = the driver's choice

  auto key() const {
    return std::tie(shader, specialization, buffer_count, push_constant_bytes, required_subgroup_size);
  }
  bool operator<(const PipelineDesc& other) const { return key() < other.key(); }
};

struct Pipeline {
  PipelineDesc desc;
  VkPipeline pipeline = VK_NULL_HANDLE;
  VkPipelineLayout layout = VK_NULL_HANDLE;
  VkDescriptorSetLayout set_layout = VK_NULL_HANDLE;
  double compile_ms = 0;  // wall time of vkCreateComputePipelines
};

// Creates pipelines once per description; the driver-level VkPipelineCache is
// kept on disk (XDG cache dir) so later processes skip recompilation.
class PipelineCache {
 public:
  explicit PipelineCache(const Context& context);
  ~PipelineCache();
  PipelineCache(const PipelineCache&) = delete;
  PipelineCache& operator=(const PipelineCache&) = delete;

  const Pipeline& get(const PipelineDesc& desc);
  // Every pipeline made so far, in creation order.
  const std::vector<const Pipeline*>& created() const { return created_; }

 private:
  const Context& context_;
  VkPipelineCache cache_ = VK_NULL_HANDLE;
  std::string cache_path_;
  std::map<PipelineDesc, std::unique_ptr<Pipeline>> pipelines_;
  std::vector<const Pipeline*> created_;
};

}  // namespace wbvh
