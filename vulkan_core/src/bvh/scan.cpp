#include "bvh/scan.h"

#include "bvh/params.h"

namespace wbvh {
namespace {
constexpr std::uint32_t kBlock = WBVH_BUILD_WORKGROUP * 4u;  // elements per scan block
std::uint32_t blocks_of(std::uint32_t count) { return (count + kBlock - 1) / kBlock; }
}  // namespace

Groups groups_for(const Context& context, std::uint64_t invocations, std::uint32_t workgroup) {
  const std::uint64_t groups = (invocations + workgroup - 1) / workgroup;
  const std::uint64_t max_x = context.properties().limits.maxComputeWorkGroupCount[0];
  if (groups <= max_x) return {static_cast<std::uint32_t>(groups), 1};
  return {static_cast<std::uint32_t>(max_x), static_cast<std::uint32_t>((groups + max_x - 1) / max_x)};
}

Scanner::Scanner(const Context& context, PipelineCache& pipelines, std::uint32_t max_count)
    : pipelines_(pipelines) {
  for (std::uint32_t n = max_count; n > kBlock; n = blocks_of(n))
    block_sums_.emplace_back(context, std::uint64_t(blocks_of(n)) * 4, "scan block sums");
}

void Scanner::record(Commands& commands, const Buffer& data, std::uint32_t count, const Buffer& totals,
                     std::uint32_t total_slot) {
  record_level(commands, data, count, 0, totals, total_slot);
}

void Scanner::record_level(Commands& commands, const Buffer& data, std::uint32_t count, std::size_t level,
                           const Buffer& totals, std::uint32_t total_slot) {
  const std::uint32_t blocks = blocks_of(count);
  const bool last = blocks <= 1;
  const Pipeline& scan_blocks = pipelines_.get({"bvh/scan_blocks", {}, 3, sizeof(gpu::ScanParams)});
  const gpu::ScanParams params{count, total_slot, last ? 1u : 0u};
  const Buffer& sums = last ? totals : block_sums_.at(level);
  const std::uint32_t max_x = 65535;  // scan blocks index with global workgroup ids
  const std::uint32_t gx = blocks < max_x ? std::max(blocks, 1u) : max_x, gy = (std::max(blocks, 1u) + gx - 1) / gx;
  commands.dispatch(scan_blocks, {&data, &sums, &totals}, params, gx, gy);
  if (last) return;
  commands.barrier();
  record_level(commands, sums, blocks, level + 1, totals, total_slot);
  commands.barrier();
  commands.dispatch(pipelines_.get({"bvh/scan_add", {}, 2, sizeof(gpu::ScanParams)}), {&data, &sums}, params, gx,
                    gy);
}

}  // namespace wbvh
