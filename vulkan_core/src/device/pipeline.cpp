#include "device/pipeline.h"

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <unistd.h>

#include "common/error.h"
#include "device/embedded_shaders.h"
#include "device/vk_check.h"

namespace wbvh {
namespace {

std::span<const std::uint32_t> find_shader(const std::string& name) {
  for (const auto& shader : embedded_shaders())
    if (shader.name == name) return shader.spirv;
  throw Error("internal: no embedded shader named '" + name + "'");
}

std::string cache_file_path(const VkPhysicalDeviceProperties& props) {
  std::filesystem::path dir;
  if (const char* xdg = std::getenv("XDG_CACHE_HOME"); xdg && *xdg) dir = xdg;
  else if (const char* home = std::getenv("HOME"); home && *home) dir = std::filesystem::path(home) / ".cache";
  else return {};
  std::string uuid;
  for (auto byte : props.pipelineCacheUUID) {
    static const char* hex = "0123456789abcdef";
    uuid += hex[byte >> 4];
    uuid += hex[byte & 15];
  }
  return (dir / "wbvh" / ("pipelines-" + uuid + ".bin")).string();
}

}  // namespace

PipelineCache::PipelineCache(const Context& context) : context_(context) {
  cache_path_ = cache_file_path(context.properties());
  std::vector<char> data;
  if (!cache_path_.empty()) {
    std::ifstream in(cache_path_, std::ios::binary);
    data.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }
  VkPipelineCacheCreateInfo info{VK_STRUCTURE_TYPE_PIPELINE_CACHE_CREATE_INFO};
  info.initialDataSize = data.size();
  info.pInitialData = data.empty() ? nullptr : data.data();
  // A stale or foreign cache is ignored by the driver; an unreadable one is retried empty.
  if (vkCreatePipelineCache(context.device(), &info, nullptr, &cache_) != VK_SUCCESS) {
    info.initialDataSize = 0;
    info.pInitialData = nullptr;
    vk_check(vkCreatePipelineCache(context.device(), &info, nullptr, &cache_), "creating the pipeline cache");
  }
}

PipelineCache::~PipelineCache() {
  VkDevice device = context_.device();
  if (!cache_path_.empty() && !pipelines_.empty()) {
    std::size_t size = 0;
    if (vkGetPipelineCacheData(device, cache_, &size, nullptr) == VK_SUCCESS && size > 0) {
      std::vector<char> data(size);
      if (vkGetPipelineCacheData(device, cache_, &size, data.data()) == VK_SUCCESS) {
        // Write then rename, so concurrent processes never read a torn file.
        std::error_code ec;
        std::filesystem::create_directories(std::filesystem::path(cache_path_).parent_path(), ec);
        const std::string tmp = cache_path_ + ".tmp" + std::to_string(::getpid());
        std::ofstream(tmp, std::ios::binary).write(data.data(), static_cast<std::streamsize>(size));
        std::filesystem::rename(tmp, cache_path_, ec);
      }
    }
  }
  for (auto& [desc, p] : pipelines_) {
    vkDestroyPipeline(device, p->pipeline, nullptr);
    vkDestroyPipelineLayout(device, p->layout, nullptr);
    vkDestroyDescriptorSetLayout(device, p->set_layout, nullptr);
  }
  vkDestroyPipelineCache(device, cache_, nullptr);
}

const Pipeline& PipelineCache::get(const PipelineDesc& desc) {
  if (auto it = pipelines_.find(desc); it != pipelines_.end()) return *it->second;
  VkDevice device = context_.device();
  auto p = std::make_unique<Pipeline>();
  p->desc = desc;
  const std::string what = "creating pipeline '" + desc.shader + "'";

  std::vector<VkDescriptorSetLayoutBinding> bindings(desc.buffer_count);
  for (std::uint32_t i = 0; i < desc.buffer_count; ++i)
    bindings[i] = {i, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, 1, VK_SHADER_STAGE_COMPUTE_BIT, nullptr};
  VkDescriptorSetLayoutCreateInfo set_info{VK_STRUCTURE_TYPE_DESCRIPTOR_SET_LAYOUT_CREATE_INFO};
  set_info.flags = VK_DESCRIPTOR_SET_LAYOUT_CREATE_PUSH_DESCRIPTOR_BIT_KHR;
  set_info.bindingCount = desc.buffer_count;
  set_info.pBindings = bindings.data();
  vk_check(vkCreateDescriptorSetLayout(device, &set_info, nullptr, &p->set_layout), what);

  VkPushConstantRange range{VK_SHADER_STAGE_COMPUTE_BIT, 0, desc.push_constant_bytes};
  VkPipelineLayoutCreateInfo layout_info{VK_STRUCTURE_TYPE_PIPELINE_LAYOUT_CREATE_INFO};
  layout_info.setLayoutCount = 1;
  layout_info.pSetLayouts = &p->set_layout;
  layout_info.pushConstantRangeCount = desc.push_constant_bytes ? 1 : 0;
  layout_info.pPushConstantRanges = &range;
  vk_check(vkCreatePipelineLayout(device, &layout_info, nullptr, &p->layout), what);

  const auto spirv = find_shader(desc.shader);
  VkShaderModuleCreateInfo module_info{VK_STRUCTURE_TYPE_SHADER_MODULE_CREATE_INFO};
  module_info.codeSize = spirv.size_bytes();
  module_info.pCode = spirv.data();
  VkShaderModule module = VK_NULL_HANDLE;
  vk_check(vkCreateShaderModule(device, &module_info, nullptr, &module), what);

  std::vector<VkSpecializationMapEntry> entries(desc.specialization.size());
  for (std::uint32_t i = 0; i < entries.size(); ++i) entries[i] = {i, i * 4u, 4u};
  VkSpecializationInfo spec{static_cast<std::uint32_t>(entries.size()), entries.data(),
                            desc.specialization.size() * 4u, desc.specialization.data()};
  VkPipelineShaderStageRequiredSubgroupSizeCreateInfo subgroup{
      VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_REQUIRED_SUBGROUP_SIZE_CREATE_INFO};
  subgroup.requiredSubgroupSize = desc.required_subgroup_size;
  VkComputePipelineCreateInfo info{VK_STRUCTURE_TYPE_COMPUTE_PIPELINE_CREATE_INFO};
  info.stage = {VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO};
  info.stage.pNext = desc.required_subgroup_size ? &subgroup : nullptr;
  info.stage.stage = VK_SHADER_STAGE_COMPUTE_BIT;
  info.stage.module = module;
  info.stage.pName = "main";
  info.stage.pSpecializationInfo = entries.empty() ? nullptr : &spec;
  info.layout = p->layout;
  if (context_.capabilities().pipeline_executable_properties)
    info.flags |= VK_PIPELINE_CREATE_CAPTURE_STATISTICS_BIT_KHR;
  const auto start = std::chrono::steady_clock::now();
  const VkResult result = vkCreateComputePipelines(device, cache_, 1, &info, nullptr, &p->pipeline);
  p->compile_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  vkDestroyShaderModule(device, module, nullptr);
  vk_check(result, what);
  created_.push_back(p.get());
  return *pipelines_.emplace(desc, std::move(p)).first->second;
}

}  // namespace wbvh
