#pragma once
#include <cstdint>
#include <string>

#include "bvh/scan.h"
#include "device/buffer.h"
#include "device/commands.h"
#include "device/pipeline.h"

namespace wbvh {

// How a radix pass splits the keys (shaders/bvh/radix_*.comp, bvh/params.h):
// - kTiles (GPUs): a workgroup per tile, its histogram in shared memory,
//   keys read in coalesced rows, ranked stably with subgroup ballots (the
//   multisplit of Onesweep, Adinets & Merrill 2022) in a reduce-then-scan
//   pass: no workgroup waits on another.
// - kChunks (CPU drivers): an invocation per chunk of 1024 consecutive keys
//   with a private histogram. A CPU driver runs a workgroup's lanes as SIMD
//   vectors, where ballots, shuffles and shared atomics are loops over the
//   lanes: on lavapipe the tiles sort about 3x slower (bvh/README.md).
// - kAuto: kChunks on CPU drivers, else kTiles.
enum class RadixShape { kAuto, kTiles, kChunks };
std::string to_string(RadixShape shape);
RadixShape radix_shape_from_string(const std::string& name);  // throws wbvh::Error

// Stable LSD radix sort of (key, value) pairs of uints on the device, 8 bits
// a pass, each pass a histogram per block, one exclusive scan of them
// (bvh/scan.h) and a scatter.
class RadixSort {
 public:
  // Room for up to `max_count` pairs; throws where kTiles is asked of a
  // device whose subgroups may be narrower than its shared counts allow.
  RadixSort(const Context& context, PipelineCache& pipelines, std::uint32_t max_count,
            RadixShape shape = RadixShape::kAuto);

  RadixShape shape() const { return shape_; }

  // Records the sort of the first `count` pairs by all 32 key bits (four
  // passes, ending back in keys/values; keys_scratch and values_scratch
  // hold `count` each). Barriers before and after are the caller's.
  void record(Commands& commands, const Buffer& keys, const Buffer& values, const Buffer& keys_scratch,
              const Buffer& values_scratch, std::uint32_t count);

 private:
  std::uint32_t keys_per_block() const;

  const Context& context_;
  PipelineCache& pipelines_;
  RadixShape shape_;
  std::uint32_t max_count_;
  Scanner scanner_;
  Buffer counts_;  // the blocks' histograms, digit-major
  Buffer totals_;  // the scan's grand total (unused)
};

}  // namespace wbvh
