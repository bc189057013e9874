#pragma once
#include <array>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "bvh/bvh.h"
#include "bvh/cwbvh_encode.h"
#include "common/layout.h"

namespace wbvh {

// The compressed wide BVH (Ylitie, Karras & Laine 2017; layout in
// common/layout.h) of an 8-wide tree, encoded on the host (the reference
// of the device encoder, bvh/cwbvh_encode.h, which makes the same words):
// the same tree with its children put in slots by ray octant, 8-bit child
// boxes, and its own triangle order (each node's leaf triangles one run, in
// slot order).
struct Cwbvh {
  std::vector<std::uint32_t> nodes;        // node_count() * kCwbvhNodeWords words; the root is node 0
  std::vector<gpu::Triangle> triangles;    // in the order the nodes' triangle bases reference them
  std::vector<std::uint32_t> triangle_ids; // original index of each triangle
  // Leaves of more than kCwbvhMaxLeafTriangles triangles are split: into
  // several leaf slots of the same node where its free slots allow, else
  // into a new node of their own whose slots are the parts.
  std::uint64_t leaves_split_into_slots = 0, leaves_split_into_nodes = 0;
  std::array<std::uint64_t, gpu::kCwbvhMaxLeafTriangles + 1> leaf_slot_histogram{};  // [size]: leaf slots
  double encode_ms = 0;                    // host time of encode_cwbvh

  std::uint32_t node_count() const { return static_cast<std::uint32_t>(nodes.size() / gpu::kCwbvhNodeWords); }
  CwbvhCounts counts() const;
};

// Encodes an arity-8 `bvh` (throws wbvh::Error for another arity).
// Children go into slots by Ylitie's octant heuristic (§3.2): slot s serves
// rays whose direction has the signs of s (bit a set: axis a negative), and
// the cost of child c in slot s is dot(centroid(c) - centroid(node), d_s)
// with d_s the diagonal direction of octant s, so a ray's first slot holds
// the child reached first along its octant's diagonal. The paper solves this
// assignment by auction; this encoder assigns greedily, the cheapest free
// (child, slot) pair first, ties to the lower child then slot. Boxes are
// quantized as quantize_nodes does (contained in the decoded planes).
// Deterministic.
Cwbvh encode_cwbvh(const WideBvh& bvh);

// Where the device's encoding (bvh/cwbvh_encode.h) differs from the host
// encoder's `reference` of the same tree: the first differing node word,
// triangle, id or count; none when they are equal, bit for bit.
std::optional<std::string> cwbvh_difference(const Cwbvh& reference, const DeviceCwbvh& device);

// Slot `slot` of node `node` as the traversal decodes it.
gpu::Aabb decode_cwbvh_box(std::span<const std::uint32_t> nodes, std::uint32_t node, std::uint32_t slot);
std::uint32_t cwbvh_meta(std::span<const std::uint32_t> nodes, std::uint32_t node, std::uint32_t slot);

// A CWBVH's own statistics (the build JSON's build.cwbvh; its encode time
// is the build stage cwbvh_encode).
nlohmann::ordered_json to_json(const CwbvhCounts& counts);

}  // namespace wbvh
