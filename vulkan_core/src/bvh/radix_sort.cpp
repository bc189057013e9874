#include "bvh/radix_sort.h"

#include <algorithm>

#include "bvh/params.h"
#include "common/error.h"

namespace wbvh {
namespace {

static_assert(WBVH_RADIX_TILE < 65536u, "the tile scatter counts a tile's digits in 16 bits");
static_assert(WBVH_RADIX_BITS * 4u == 32u, "four passes sort 32-bit keys");

// Long chunks: a CPU driver's invocations run few at a time, each in order.
constexpr std::uint32_t kChunkSize = 1024;

RadixShape resolve(const Context& context, RadixShape shape) {
  if (shape != RadixShape::kAuto) return shape;
  return context.properties().deviceType == VK_PHYSICAL_DEVICE_TYPE_CPU ? RadixShape::kChunks : RadixShape::kTiles;
}

std::uint32_t blocks_of(std::uint32_t count, std::uint32_t per_block) {
  return std::max(1u, (count + per_block - 1) / per_block);
}

}  // namespace

std::string to_string(RadixShape shape) {
  switch (shape) {
    case RadixShape::kAuto: return "auto";
    case RadixShape::kTiles: return "tiles";
    case RadixShape::kChunks: return "chunks";
  }
  return "?";
}

RadixShape radix_shape_from_string(const std::string& name) {
  for (RadixShape shape : {RadixShape::kAuto, RadixShape::kTiles, RadixShape::kChunks})
    if (to_string(shape) == name) return shape;
  throw Error("unknown radix sort shape '" + name + "' (auto, tiles or chunks)");
}

std::uint32_t RadixSort::keys_per_block() const { return shape_ == RadixShape::kTiles ? WBVH_RADIX_TILE : kChunkSize; }

RadixSort::RadixSort(const Context& context, PipelineCache& pipelines, std::uint32_t max_count, RadixShape shape)
    : context_(context),
      pipelines_(pipelines),
      shape_(resolve(context, shape)),
      max_count_(max_count),
      scanner_(context, pipelines, WBVH_RADIX_DIGITS * blocks_of(max_count, keys_per_block())),
      counts_(context, std::uint64_t(WBVH_RADIX_DIGITS) * blocks_of(max_count, keys_per_block()) * 4, "radix counts"),
      totals_(context, 4, "radix scan total") {
  if (shape_ != RadixShape::kTiles) return;
  const DeviceCapabilities& caps = context.capabilities();
  const std::uint32_t narrowest = caps.subgroup_size_control ? caps.min_subgroup_size : caps.subgroup_size;
  if (narrowest < WBVH_RADIX_MIN_SUBGROUP || WBVH_RADIX_WORKGROUP % narrowest != 0)
    throw Error("the tiled radix sort needs subgroups of " + std::to_string(WBVH_RADIX_MIN_SUBGROUP) + " to " +
                std::to_string(WBVH_RADIX_WORKGROUP) + " lanes (a power of two); " + context.properties().deviceName +
                " may run " + std::to_string(narrowest));
}

void RadixSort::record(Commands& commands, const Buffer& keys, const Buffer& values, const Buffer& keys_scratch,
                       const Buffer& values_scratch, std::uint32_t count) {
  if (count > max_count_)
    throw Error("internal: radix sort of " + std::to_string(count) + " pairs, room for " + std::to_string(max_count_));
  if (count == 0) return;
  const bool tiles = shape_ == RadixShape::kTiles;
  const std::uint32_t blocks = blocks_of(count, keys_per_block());
  // A workgroup per tile; chunks: an invocation per chunk.
  const Groups g = tiles ? groups_for(context_, blocks, 1) : groups_for(context_, blocks);
  const Pipeline& histogram = pipelines_.get(
      {tiles ? "bvh/radix_tile_histogram" : "bvh/radix_chunk_histogram", {}, 2, sizeof(gpu::RadixParams)});
  const Pipeline& scatter = pipelines_.get(
      {tiles ? "bvh/radix_tile_scatter" : "bvh/radix_chunk_scatter", {}, 5, sizeof(gpu::RadixParams)});
  for (std::uint32_t pass = 0; pass < 4; ++pass) {
    const bool even = pass % 2 == 0;
    const Buffer& keys_in = even ? keys : keys_scratch;
    const Buffer& keys_out = even ? keys_scratch : keys;
    const Buffer& values_in = even ? values : values_scratch;
    const Buffer& values_out = even ? values_scratch : values;
    const gpu::RadixParams params{count, blocks, kChunkSize, pass * WBVH_RADIX_BITS};
    if (pass > 0) commands.barrier();
    commands.dispatch(histogram, {&keys_in, &counts_}, params, g.x, g.y);
    commands.barrier();
    scanner_.record(commands, counts_, WBVH_RADIX_DIGITS * blocks, totals_, 0);
    commands.barrier();
    commands.dispatch(scatter, {&keys_in, &values_in, &keys_out, &values_out, &counts_}, params, g.x, g.y);
  }
}

}  // namespace wbvh
