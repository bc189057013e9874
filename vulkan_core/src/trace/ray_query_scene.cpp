#include "trace/ray_query_scene.h"

#include <algorithm>
#include <chrono>
#include <optional>

#include "common/error.h"
#include "common/statistics.h"
#include "device/commands.h"
#include "device/timestamps.h"
#include "device/vk_check.h"

namespace wbvh {

// The extension's entry points: the loader exports only core functions.
struct RayQueryScene::Functions {
  PFN_vkCreateAccelerationStructureKHR create;
  PFN_vkDestroyAccelerationStructureKHR destroy;
  PFN_vkGetAccelerationStructureBuildSizesKHR build_sizes;
  PFN_vkCmdBuildAccelerationStructuresKHR build;
  PFN_vkCmdWriteAccelerationStructuresPropertiesKHR write_properties;
  PFN_vkCmdCopyAccelerationStructureKHR copy;
  PFN_vkGetAccelerationStructureDeviceAddressKHR address;
};

namespace {

template <class F>
F load(VkDevice device, const char* name) {
  auto f = reinterpret_cast<F>(vkGetDeviceProcAddr(device, name));
  if (!f) throw Error(std::string("the driver has no ") + name, ExitCode::kUnsupported);
  return f;
}

// Timestamp pairs around the build's stages, in this order.
constexpr const char* kStages[] = {"blas", "compact", "tlas"};
constexpr std::uint32_t kStageCount = std::size(kStages);

constexpr VkBufferUsageFlags kBuildInput = VK_BUFFER_USAGE_ACCELERATION_STRUCTURE_BUILD_INPUT_READ_ONLY_BIT_KHR;
constexpr VkBufferUsageFlags kStructureStorage = VK_BUFFER_USAGE_ACCELERATION_STRUCTURE_STORAGE_BIT_KHR;

// Acceleration-structure builds and copies finish before later ones and the
// trace kernels read what they wrote.
void structure_barrier(Commands& commands) {
  VkMemoryBarrier b{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
  b.srcAccessMask = VK_ACCESS_ACCELERATION_STRUCTURE_WRITE_BIT_KHR;
  b.dstAccessMask = VK_ACCESS_ACCELERATION_STRUCTURE_READ_BIT_KHR | VK_ACCESS_ACCELERATION_STRUCTURE_WRITE_BIT_KHR;
  vkCmdPipelineBarrier(commands.handle(), VK_PIPELINE_STAGE_ACCELERATION_STRUCTURE_BUILD_BIT_KHR,
                       VK_PIPELINE_STAGE_ACCELERATION_STRUCTURE_BUILD_BIT_KHR | VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, 0,
                       1, &b, 0, nullptr, 0, nullptr);
}

VkDeviceSize scratch_alignment(const Context& context) {
  VkPhysicalDeviceAccelerationStructurePropertiesKHR properties{
      VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_ACCELERATION_STRUCTURE_PROPERTIES_KHR};
  VkPhysicalDeviceProperties2 props{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_PROPERTIES_2, &properties};
  vkGetPhysicalDeviceProperties2(context.physical_device(), &props);
  return std::max<VkDeviceSize>(1, properties.minAccelerationStructureScratchOffsetAlignment);
}

VkDeviceAddress align_up(VkDeviceAddress address, VkDeviceSize alignment) {
  return (address + alignment - 1) / alignment * alignment;
}

}  // namespace

VkAccelerationStructureKHR RayQueryScene::create_structure(const Buffer& storage,
                                                           VkAccelerationStructureTypeKHR type) const {
  VkAccelerationStructureCreateInfoKHR info{VK_STRUCTURE_TYPE_ACCELERATION_STRUCTURE_CREATE_INFO_KHR};
  info.buffer = storage.handle();
  info.size = storage.bytes();
  info.type = type;
  VkAccelerationStructureKHR structure = VK_NULL_HANDLE;
  vk_check(vk_->create(context_.device(), &info, nullptr, &structure), "creating acceleration structure '" +
                                                                           storage.name() + "'");
  return structure;
}

RayQueryScene::RayQueryScene(const Context& context, std::span<const gpu::Triangle> triangles)
    : context_(context),
      vk_(std::make_unique<const Functions>(Functions{
          load<PFN_vkCreateAccelerationStructureKHR>(context.device(), "vkCreateAccelerationStructureKHR"),
          load<PFN_vkDestroyAccelerationStructureKHR>(context.device(), "vkDestroyAccelerationStructureKHR"),
          load<PFN_vkGetAccelerationStructureBuildSizesKHR>(context.device(),
                                                            "vkGetAccelerationStructureBuildSizesKHR"),
          load<PFN_vkCmdBuildAccelerationStructuresKHR>(context.device(), "vkCmdBuildAccelerationStructuresKHR"),
          load<PFN_vkCmdWriteAccelerationStructuresPropertiesKHR>(context.device(),
                                                                  "vkCmdWriteAccelerationStructuresPropertiesKHR"),
          load<PFN_vkCmdCopyAccelerationStructureKHR>(context.device(), "vkCmdCopyAccelerationStructureKHR"),
          load<PFN_vkGetAccelerationStructureDeviceAddressKHR>(context.device(),
                                                               "vkGetAccelerationStructureDeviceAddressKHR")})),
      triangles_(context, triangles.size_bytes(), "ray query triangles", kBuildInput) {
  if (!context.capabilities().ray_query)
    throw Error("internal: the ray query scene needs a context made with ray_query");
  if (triangles.empty()) throw Error("--backend ray_query: the scene has no triangles");
  triangles_.upload(triangles);
  const auto primitives = static_cast<std::uint32_t>(triangles.size());
  const VkDevice device = context.device();

  // The bottom level: one opaque geometry, the triangles' 3N vertices without indices.
  VkAccelerationStructureGeometryKHR mesh{VK_STRUCTURE_TYPE_ACCELERATION_STRUCTURE_GEOMETRY_KHR};
  mesh.geometryType = VK_GEOMETRY_TYPE_TRIANGLES_KHR;
  mesh.flags = VK_GEOMETRY_OPAQUE_BIT_KHR;
  auto& vertices = mesh.geometry.triangles;
  vertices.sType = VK_STRUCTURE_TYPE_ACCELERATION_STRUCTURE_GEOMETRY_TRIANGLES_DATA_KHR;
  vertices.vertexFormat = VK_FORMAT_R32G32B32_SFLOAT;
  vertices.vertexData.deviceAddress = triangles_.address();
  vertices.vertexStride = 3 * sizeof(float);
  vertices.maxVertex = 3 * primitives - 1;
  vertices.indexType = VK_INDEX_TYPE_NONE_KHR;
  VkAccelerationStructureBuildGeometryInfoKHR blas_build{
      VK_STRUCTURE_TYPE_ACCELERATION_STRUCTURE_BUILD_GEOMETRY_INFO_KHR};
  blas_build.type = VK_ACCELERATION_STRUCTURE_TYPE_BOTTOM_LEVEL_KHR;
  blas_build.flags = VK_BUILD_ACCELERATION_STRUCTURE_PREFER_FAST_TRACE_BIT_KHR |
                     VK_BUILD_ACCELERATION_STRUCTURE_ALLOW_COMPACTION_BIT_KHR;
  blas_build.mode = VK_BUILD_ACCELERATION_STRUCTURE_MODE_BUILD_KHR;
  blas_build.geometryCount = 1;
  blas_build.pGeometries = &mesh;
  VkAccelerationStructureBuildSizesInfoKHR blas_sizes{VK_STRUCTURE_TYPE_ACCELERATION_STRUCTURE_BUILD_SIZES_INFO_KHR};
  vk_->build_sizes(device, VK_ACCELERATION_STRUCTURE_BUILD_TYPE_DEVICE_KHR, &blas_build, &primitives, &blas_sizes);

  // The top level: one identity instance of the (compacted) bottom level.
  VkAccelerationStructureGeometryKHR instances{VK_STRUCTURE_TYPE_ACCELERATION_STRUCTURE_GEOMETRY_KHR};
  instances.geometryType = VK_GEOMETRY_TYPE_INSTANCES_KHR;
  instances.flags = VK_GEOMETRY_OPAQUE_BIT_KHR;
  instances.geometry.instances.sType = VK_STRUCTURE_TYPE_ACCELERATION_STRUCTURE_GEOMETRY_INSTANCES_DATA_KHR;
  VkAccelerationStructureBuildGeometryInfoKHR tlas_build{
      VK_STRUCTURE_TYPE_ACCELERATION_STRUCTURE_BUILD_GEOMETRY_INFO_KHR};
  tlas_build.type = VK_ACCELERATION_STRUCTURE_TYPE_TOP_LEVEL_KHR;
  tlas_build.flags = VK_BUILD_ACCELERATION_STRUCTURE_PREFER_FAST_TRACE_BIT_KHR;
  tlas_build.mode = VK_BUILD_ACCELERATION_STRUCTURE_MODE_BUILD_KHR;
  tlas_build.geometryCount = 1;
  tlas_build.pGeometries = &instances;
  const std::uint32_t instance_count = 1;
  VkAccelerationStructureBuildSizesInfoKHR tlas_sizes{VK_STRUCTURE_TYPE_ACCELERATION_STRUCTURE_BUILD_SIZES_INFO_KHR};
  vk_->build_sizes(device, VK_ACCELERATION_STRUCTURE_BUILD_TYPE_DEVICE_KHR, &tlas_build, &instance_count, &tlas_sizes);

  const VkDeviceSize alignment = scratch_alignment(context);
  memory_.scratch_bytes = std::max(blas_sizes.buildScratchSize, tlas_sizes.buildScratchSize);
  Buffer scratch(context, memory_.scratch_bytes + alignment, "acceleration structure scratch");
  const VkDeviceAddress scratch_address = align_up(scratch.address(), alignment);
  memory_.blas_bytes = blas_sizes.accelerationStructureSize;
  memory_.tlas_bytes = tlas_sizes.accelerationStructureSize;
  memory_.vertex_bytes = triangles.size_bytes();

  Timestamps timestamps(context, 2 * kStageCount);
  VkQueryPoolCreateInfo pool_info{VK_STRUCTURE_TYPE_QUERY_POOL_CREATE_INFO};
  pool_info.queryType = VK_QUERY_TYPE_ACCELERATION_STRUCTURE_COMPACTED_SIZE_KHR;
  pool_info.queryCount = 1;
  VkQueryPool compacted_size_pool = VK_NULL_HANDLE;
  vk_check(vkCreateQueryPool(device, &pool_info, nullptr, &compacted_size_pool), "creating a compacted-size query");

  // Build the BLAS and ask for its compacted size: the copy needs it on the host.
  Buffer built(context, blas_sizes.accelerationStructureSize, "BLAS (as built)", kStructureStorage);
  VkAccelerationStructureKHR built_blas = create_structure(built, VK_ACCELERATION_STRUCTURE_TYPE_BOTTOM_LEVEL_KHR);
  Commands commands(context);
  timestamps.reset(commands);
  vkCmdResetQueryPool(commands.handle(), compacted_size_pool, 0, 1);
  blas_build.dstAccelerationStructure = built_blas;
  blas_build.scratchData.deviceAddress = scratch_address;
  const VkAccelerationStructureBuildRangeInfoKHR blas_range{primitives, 0, 0, 0};
  const VkAccelerationStructureBuildRangeInfoKHR* blas_ranges = &blas_range;
  timestamps.write(commands, 0);
  vk_->build(commands.handle(), 1, &blas_build, &blas_ranges);
  structure_barrier(commands);
  timestamps.write(commands, 1);
  vk_->write_properties(commands.handle(), 1, &built_blas, VK_QUERY_TYPE_ACCELERATION_STRUCTURE_COMPACTED_SIZE_KHR,
                        compacted_size_pool, 0);
  commands.submit_and_wait("building the BLAS (ray query)");
  VkDeviceSize compacted = 0;
  const VkResult queried = vkGetQueryPoolResults(device, compacted_size_pool, 0, 1, sizeof(compacted), &compacted,
                                                 sizeof(compacted), VK_QUERY_RESULT_64_BIT | VK_QUERY_RESULT_WAIT_BIT);
  vkDestroyQueryPool(device, compacted_size_pool, nullptr);
  vk_check(queried, "reading the BLAS's compacted size");
  memory_.blas_compacted_bytes = compacted;

  // Compact into a buffer of that size, then build the TLAS over it.
  blas_buffer_.emplace(context, compacted, "BLAS (compacted)", kStructureStorage);
  blas_ = create_structure(*blas_buffer_, VK_ACCELERATION_STRUCTURE_TYPE_BOTTOM_LEVEL_KHR);
  VkAccelerationStructureDeviceAddressInfoKHR blas_address{
      VK_STRUCTURE_TYPE_ACCELERATION_STRUCTURE_DEVICE_ADDRESS_INFO_KHR};
  blas_address.accelerationStructure = blas_;
  VkAccelerationStructureInstanceKHR instance{};
  instance.transform.matrix[0][0] = instance.transform.matrix[1][1] = instance.transform.matrix[2][2] = 1.0f;
  instance.mask = 0xFF;
  instance.flags = VK_GEOMETRY_INSTANCE_TRIANGLE_FACING_CULL_DISABLE_BIT_KHR;
  instance.accelerationStructureReference = vk_->address(device, &blas_address);
  Buffer instance_buffer(context, sizeof(instance), "TLAS instance", kBuildInput);
  instance_buffer.upload(&instance, sizeof(instance));
  tlas_buffer_.emplace(context, tlas_sizes.accelerationStructureSize, "TLAS", kStructureStorage);
  tlas_ = create_structure(*tlas_buffer_, VK_ACCELERATION_STRUCTURE_TYPE_TOP_LEVEL_KHR);

  VkCopyAccelerationStructureInfoKHR copy{VK_STRUCTURE_TYPE_COPY_ACCELERATION_STRUCTURE_INFO_KHR};
  copy.src = built_blas;
  copy.dst = blas_;
  copy.mode = VK_COPY_ACCELERATION_STRUCTURE_MODE_COMPACT_KHR;
  timestamps.write(commands, 2);
  vk_->copy(commands.handle(), &copy);
  structure_barrier(commands);
  timestamps.write(commands, 3);
  instances.geometry.instances.data.deviceAddress = instance_buffer.address();
  tlas_build.dstAccelerationStructure = tlas_;
  tlas_build.scratchData.deviceAddress = scratch_address;
  const VkAccelerationStructureBuildRangeInfoKHR tlas_range{instance_count, 0, 0, 0};
  const VkAccelerationStructureBuildRangeInfoKHR* tlas_ranges = &tlas_range;
  timestamps.write(commands, 4);
  vk_->build(commands.handle(), 1, &tlas_build, &tlas_ranges);
  structure_barrier(commands);
  timestamps.write(commands, 5);
  commands.submit_and_wait("compacting the BLAS and building the TLAS (ray query)");
  vk_->destroy(device, built_blas, nullptr);

  VkAccelerationStructureDeviceAddressInfoKHR tlas_address{
      VK_STRUCTURE_TYPE_ACCELERATION_STRUCTURE_DEVICE_ADDRESS_INFO_KHR};
  tlas_address.accelerationStructure = tlas_;
  tlas_address_ = vk_->address(device, &tlas_address);
  const auto ticks = timestamps.read();
  double total = 0;
  for (std::uint32_t s = 0; s < kStageCount; ++s) total += stage_ms_[kStages[s]] = timestamps.elapsed_ms(ticks, 2 * s, 2 * s + 1);
  stage_ms_["total"] = total;
}

RayQueryScene::~RayQueryScene() {
  vkDeviceWaitIdle(context_.device());  // a trace may still read them
  if (tlas_) vk_->destroy(context_.device(), tlas_, nullptr);
  if (blas_) vk_->destroy(context_.device(), blas_, nullptr);
}

TimedRayQueryBuild build_ray_query_timed(const Context& context, std::span<const gpu::Triangle> triangles,
                                         std::uint32_t warm_builds) {
  TimedRayQueryBuild timed;
  for (std::uint32_t b = 0; b <= warm_builds; ++b) {
    timed.scene.reset();  // its buffers go before the next build's
    const auto start = std::chrono::steady_clock::now();
    timed.scene = std::make_unique<RayQueryScene>(context, triangles);
    const double host_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
    if (b == 0) {
      timed.timing.cold_host_ms = host_ms;
      continue;
    }
    timed.timing.host_samples_ms.push_back(host_ms);
    for (const auto& [stage, ms] : timed.scene->stage_ms()) timed.timing.stage_samples_ms[stage].push_back(ms);
  }
  timed.stage_ms = timed.scene->stage_ms();
  if (warm_builds > 0)
    for (auto& [stage, ms] : timed.stage_ms) ms = median(timed.timing.stage_samples_ms[stage]);
  return timed;
}

}  // namespace wbvh
