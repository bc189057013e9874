#include "measure/pipeline_stats.h"

#include <vector>

#include "device/vk_check.h"

namespace wbvh {

nlohmann::ordered_json pipeline_statistics(const Context& context, std::span<const Pipeline* const> pipelines) {
  if (!context.capabilities().pipeline_executable_properties) return {{"available", false}};
  VkDevice device = context.device();
  const auto get_properties = reinterpret_cast<PFN_vkGetPipelineExecutablePropertiesKHR>(
      vkGetDeviceProcAddr(device, "vkGetPipelineExecutablePropertiesKHR"));
  const auto get_statistics = reinterpret_cast<PFN_vkGetPipelineExecutableStatisticsKHR>(
      vkGetDeviceProcAddr(device, "vkGetPipelineExecutableStatisticsKHR"));
  if (!get_properties || !get_statistics) return {{"available", false}};

  nlohmann::ordered_json by_shader;
  for (const Pipeline* p : pipelines) {
    VkPipelineInfoKHR info{VK_STRUCTURE_TYPE_PIPELINE_INFO_KHR};
    info.pipeline = p->pipeline;
    std::uint32_t count = 0;
    vk_check(get_properties(device, &info, &count, nullptr), "listing pipeline executables");
    std::vector<VkPipelineExecutablePropertiesKHR> executables(
        count, {VK_STRUCTURE_TYPE_PIPELINE_EXECUTABLE_PROPERTIES_KHR});
    vk_check(get_properties(device, &info, &count, executables.data()), "listing pipeline executables");
    nlohmann::ordered_json list = nlohmann::ordered_json::array();
    for (std::uint32_t e = 0; e < count; ++e) {
      VkPipelineExecutableInfoKHR exec{VK_STRUCTURE_TYPE_PIPELINE_EXECUTABLE_INFO_KHR};
      exec.pipeline = p->pipeline;
      exec.executableIndex = e;
      std::uint32_t stat_count = 0;
      vk_check(get_statistics(device, &exec, &stat_count, nullptr), "reading pipeline statistics");
      std::vector<VkPipelineExecutableStatisticKHR> stats(stat_count,
                                                          {VK_STRUCTURE_TYPE_PIPELINE_EXECUTABLE_STATISTIC_KHR});
      vk_check(get_statistics(device, &exec, &stat_count, stats.data()), "reading pipeline statistics");
      nlohmann::ordered_json values;
      for (const auto& s : stats) {
        switch (s.format) {
          case VK_PIPELINE_EXECUTABLE_STATISTIC_FORMAT_BOOL32_KHR: values[s.name] = bool(s.value.b32); break;
          case VK_PIPELINE_EXECUTABLE_STATISTIC_FORMAT_INT64_KHR: values[s.name] = s.value.i64; break;
          case VK_PIPELINE_EXECUTABLE_STATISTIC_FORMAT_UINT64_KHR: values[s.name] = s.value.u64; break;
          case VK_PIPELINE_EXECUTABLE_STATISTIC_FORMAT_FLOAT64_KHR: values[s.name] = s.value.f64; break;
          default: break;
        }
      }
      list.push_back({{"executable", executables[e].name},
                      {"description", executables[e].description},
                      {"subgroup_size", executables[e].subgroupSize},
                      {"statistics", values}});
    }
    by_shader[p->desc.shader] = list;
  }
  return {{"available", true}, {"pipelines", by_shader}};
}

}  // namespace wbvh
