#pragma once
#include <array>
#include <cstdint>
#include <optional>
#include <vector>

#include "common/layout.h"
#include "device/buffer.h"
#include "device/commands.h"
#include "device/context.h"
#include "device/pipeline.h"

namespace wbvh {

// The counts of a CWBVH encoding (nodes/cwbvh.h), from either encoder.
struct CwbvhCounts {
  std::uint32_t node_count = 0, triangle_count = 0;
  std::uint64_t leaves_split_into_slots = 0, leaves_split_into_nodes = 0;
  std::array<std::uint64_t, gpu::kCwbvhMaxLeafTriangles + 1> leaf_slot_histogram{};  // [size]: leaf slots
};

// The CWBVH encoded on the device (shaders/bvh/cwbvh_encode*.comp) from
// the device-built 8-wide tree: the nodes, triangle order and counts the
// host encoder (nodes/cwbvh.cpp, the reference) makes, bit for bit.
struct DeviceCwbvh {
  std::uint32_t capacity = 0;           // nodes there is room for
  std::optional<Buffer> nodes;          // capacity * kCwbvhNodeWords words, the first counts().node_count used
  std::optional<Buffer> triangles;      // in the order the nodes' triangle bases reference them
  std::optional<Buffer> triangle_ids;   // original index of each
  std::optional<Buffer> globals;        // the encoder's state and counts (params.h)

  // Read after the build; throws where a node spans more than float range
  // (as the host encoder) or the encoding did not complete.
  CwbvhCounts counts() const;
  std::vector<std::uint32_t> download_nodes(std::uint32_t node_count) const;
};

// How the encoder's levels run (bvh/device_build.cpp chooses, as for the
// wide conversion): one persistent dispatch of `workgroups` with occupancy
// discovery (window, target), or dispatches of `workgroups` per level whose
// lanes take runs of at least `run` entries.
struct CwbvhLaunch {
  bool persistent = false;
  std::uint32_t workgroups = 0, window = 0, target = 0, run = 0;
};

// The 8-wide tree the encoder reads: the device build's nodes, reordered
// triangles and their ids (bvh/device_build.h, DeviceBvh).
struct WideBuffers {
  std::uint32_t arity = 0, triangle_count = 0;
  const Buffer *nodes = nullptr, *triangles = nullptr, *triangle_ids = nullptr;
};

// Records the encoding of the 8-wide tree `wide` (complete when the
// recording runs) into `commands`: the persistent
// dispatch, or `levels` level dispatches that do nothing until the wide
// conversion (its globals `widen_globals`) has ended, so that they can
// follow each of its batches. `capacity`: the CWBVH nodes there is room
// for (at least the wide nodes plus the leaves of more than 3 triangles).
// Throws kUnsupported where the device lacks shaderFloat64.
class CwbvhEncoder {
 public:
  CwbvhEncoder(const Context& context, const WideBuffers& wide, std::uint32_t capacity, const CwbvhLaunch& launch);
  void record(Commands& commands, PipelineCache& pipelines, const Buffer& widen_globals, std::uint32_t levels);
  DeviceCwbvh take() { return std::move(out_); }

 private:
  const Context& context_;
  WideBuffers wide_;
  CwbvhLaunch launch_;
  Buffer levels_;
  DeviceCwbvh out_;
  bool cleared_ = false;  // the globals zeroed (once: the level dispatches run in one recording only)
};

}  // namespace wbvh
