#pragma once
#include <cstdint>
#include <vector>

#include "bvh/params.h"
#include "device/buffer.h"
#include "device/commands.h"
#include "device/pipeline.h"

namespace wbvh {

// Device exclusive prefix sum of uint arrays, in place, in levels of
// blocks (shaders/bvh/scan_*.comp); the grand total lands in a slot of
// the `totals` buffer. Scratch is sized once for the largest array.
class Scanner {
 public:
  Scanner(const Context& context, PipelineCache& pipelines, std::uint32_t max_count);

  void record(Commands& commands, const Buffer& data, std::uint32_t count, const Buffer& totals,
              std::uint32_t total_slot);

 private:
  void record_level(Commands& commands, const Buffer& data, std::uint32_t count, std::size_t level,
                    const Buffer& totals, std::uint32_t total_slot);

  PipelineCache& pipelines_;
  std::vector<Buffer> block_sums_;  // one per level below the top
};

// Workgroup counts for `invocations` in workgroups of `workgroup`, wrapped
// into Y past the device's X limit (shaders use global_index()).
struct Groups {
  std::uint32_t x = 0, y = 1;
};
Groups groups_for(const Context& context, std::uint64_t invocations, std::uint32_t workgroup = WBVH_BUILD_WORKGROUP);

}  // namespace wbvh
