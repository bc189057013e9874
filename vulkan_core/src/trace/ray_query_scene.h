#pragma once
#include <vulkan/vulkan.h>

#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <span>
#include <string>

#include "bvh/device_build.h"
#include "common/layout.h"
#include "device/buffer.h"
#include "device/context.h"

namespace wbvh {

// Bytes the driver's acceleration structures take.
struct RayQueryMemory {
  VkDeviceSize blas_bytes = 0;            // as built, before compaction
  VkDeviceSize blas_compacted_bytes = 0;  // what is kept
  VkDeviceSize tlas_bytes = 0;
  VkDeviceSize scratch_bytes = 0;         // the larger build's (one scratch buffer serves both)
  VkDeviceSize vertex_bytes = 0;          // the triangles the BLAS is built from (the shade stage reads them too)
};

// The driver's own acceleration structures over a mesh (--backend ray_query),
// built on the device as an engine would: one bottom-level structure (one
// opaque triangle geometry, PREFER_FAST_TRACE | ALLOW_COMPACTION), compacted,
// and a top-level structure with one identity instance of it. The BLAS is
// built from the mesh's triangles in their own order, so a ray query's
// primitive index is the mesh's triangle index: the hit records and the
// shade stage use it as it is. Needs a context made with ray_query.
class RayQueryScene {
 public:
  RayQueryScene(const Context& context, std::span<const gpu::Triangle> triangles);
  ~RayQueryScene();
  RayQueryScene(const RayQueryScene&) = delete;
  RayQueryScene& operator=(const RayQueryScene&) = delete;

  // What the ray query kernel traces against (its push constants carry it).
  VkDeviceAddress tlas_address() const { return tlas_address_; }
  // The TLAS's storage, bound where the wide BVH's nodes are for the other kernels.
  const Buffer& tlas_buffer() const { return *tlas_buffer_; }
  // The mesh's triangles in their own order (layout.h Triangle).
  const Buffer& triangles() const { return triangles_; }
  const RayQueryMemory& memory() const { return memory_; }
  // Device time of each stage (timestamps around it): blas, compact, tlas; and total.
  const std::map<std::string, double>& stage_ms() const { return stage_ms_; }

 private:
  struct Functions;
  VkAccelerationStructureKHR create_structure(const Buffer& storage, VkAccelerationStructureTypeKHR type) const;

  const Context& context_;
  std::unique_ptr<const Functions> vk_;
  Buffer triangles_;
  std::optional<Buffer> blas_buffer_, tlas_buffer_;
  VkAccelerationStructureKHR blas_ = VK_NULL_HANDLE, tlas_ = VK_NULL_HANDLE;
  VkDeviceAddress tlas_address_ = 0;
  RayQueryMemory memory_;
  std::map<std::string, double> stage_ms_;
};

// The driver's build timed as build_timed times ours (bvh/device_build.h):
// one cold build, then `warm_builds` timed ones; `scene` is the last, its
// stage_ms the medians over the warm builds.
struct TimedRayQueryBuild {
  std::unique_ptr<RayQueryScene> scene;
  std::map<std::string, double> stage_ms;
  BuildTiming timing;
};
TimedRayQueryBuild build_ray_query_timed(const Context& context, std::span<const gpu::Triangle> triangles,
                                         std::uint32_t warm_builds);

}  // namespace wbvh
