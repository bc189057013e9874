#include "nodes/cwbvh.h"

#include <algorithm>
#include <chrono>
#include <cstring>
#include <deque>
#include <limits>

#include "common/error.h"
#include "nodes/quantize.h"

namespace wbvh {
namespace {

using gpu::kCwbvhArity;
using gpu::kCwbvhMaxLeafTriangles;

// A child of a node being encoded: an internal node of the wide tree, a
// leaf too large for its node's free slots that becomes a node of its own,
// or a leaf of at most kCwbvhMaxLeafTriangles triangles (a range of the
// wide tree's triangle order).
struct Child {
  enum class Kind { kNode, kLeafNode, kLeaf } kind = Kind::kNode;
  gpu::Aabb box{};
  std::uint32_t wide_node = 0;
  std::uint32_t first = 0, count = 0;
};

// A node to encode: its index in the output and its children.
struct Job {
  std::uint32_t index;
  std::vector<Child> children;
};

std::uint32_t parts_of(std::uint32_t triangles) { return (triangles + kCwbvhMaxLeafTriangles - 1) / kCwbvhMaxLeafTriangles; }

gpu::Aabb union_of(const gpu::Aabb& a, const gpu::Aabb& b) {
  return {std::min(a.min_x, b.min_x), std::min(a.min_y, b.min_y), std::min(a.min_z, b.min_z),
          std::max(a.max_x, b.max_x), std::max(a.max_y, b.max_y), std::max(a.max_z, b.max_z)};
}

gpu::Aabb triangle_box(const gpu::Triangle& t) {
  return {std::min({t.v0x, t.v1x, t.v2x}), std::min({t.v0y, t.v1y, t.v2y}), std::min({t.v0z, t.v1z, t.v2z}),
          std::max({t.v0x, t.v1x, t.v2x}), std::max({t.v0y, t.v1y, t.v2y}), std::max({t.v0z, t.v1z, t.v2z})};
}

// The leaf of triangles [first, first + count) as parts of at most
// kCwbvhMaxLeafTriangles, each boxed by its own triangles.
void append_leaf_parts(const WideBvh& bvh, std::uint32_t first, std::uint32_t count, std::vector<Child>& out) {
  for (std::uint32_t start = first; start < first + count; start += kCwbvhMaxLeafTriangles) {
    Child part{Child::Kind::kLeaf, triangle_box(bvh.triangles[start]), 0, start,
               std::min(kCwbvhMaxLeafTriangles, first + count - start)};
    for (std::uint32_t t = start + 1; t < part.first + part.count; ++t)
      part.box = union_of(part.box, triangle_box(bvh.triangles[t]));
    out.push_back(part);
  }
}

// The slots of wide node `n`'s children: leaves split into parts, except
// that while they need more than 8 slots the leaf of the most parts (the
// first of them) becomes a node of its own.
std::vector<Child> children_of(const WideBvh& bvh, std::uint32_t n, Cwbvh& out) {
  std::vector<Child> wide;
  for (std::uint32_t c = 0; c < bvh.child_count(n); ++c) {
    const std::uint32_t ref = bvh.child_ref(n, c);
    if (ref & gpu::kLeafFlag)
      wide.push_back({Child::Kind::kLeaf, bvh.child_box(n, c), 0, ref & gpu::kLeafFirstMask,
                      (ref >> gpu::kLeafCountShift) & gpu::kLeafCountMask});
    else
      wide.push_back({Child::Kind::kNode, bvh.child_box(n, c), ref, 0, 0});
  }
  auto slots = [&] {
    std::uint32_t total = 0;
    for (const Child& c : wide) total += c.kind == Child::Kind::kLeaf ? parts_of(c.count) : 1;
    return total;
  };
  while (slots() > kCwbvhArity) {
    Child* largest = nullptr;
    for (Child& c : wide)
      if (c.kind == Child::Kind::kLeaf && (!largest || parts_of(c.count) > parts_of(largest->count))) largest = &c;
    largest->kind = Child::Kind::kLeafNode;  // a leaf of one part would not reduce the slots: there is a larger one
    ++out.leaves_split_into_nodes;
  }
  std::vector<Child> result;
  for (const Child& c : wide) {
    if (c.kind != Child::Kind::kLeaf) {
      result.push_back(c);
      continue;
    }
    if (c.count > kCwbvhMaxLeafTriangles) ++out.leaves_split_into_slots;
    append_leaf_parts(bvh, c.first, c.count, result);
  }
  return result;
}

// slot_of[c]: the slot of child c by the octant heuristic (cwbvh.h).
std::array<std::uint32_t, kCwbvhArity> assign_slots(const std::vector<Child>& children) {
  gpu::Aabb node = children.front().box;
  for (const Child& c : children) node = union_of(node, c.box);
  auto centre = [](const gpu::Aabb& b, std::uint32_t a) { return 0.5 * (double((&b.min_x)[a]) + (&b.max_x)[a]); };
  std::array<std::array<double, kCwbvhArity>, kCwbvhArity> cost{};
  for (std::size_t c = 0; c < children.size(); ++c)
    for (std::uint32_t s = 0; s < kCwbvhArity; ++s)
      for (std::uint32_t a = 0; a < 3; ++a)
        cost[c][s] += (centre(children[c].box, a) - centre(node, a)) * (((s >> a) & 1u) ? -1.0 : 1.0);
  std::array<std::uint32_t, kCwbvhArity> slot_of{};
  std::array<bool, kCwbvhArity> child_done{}, slot_taken{};
  for (std::size_t round = 0; round < children.size(); ++round) {
    double best = std::numeric_limits<double>::infinity();
    std::size_t best_child = 0;
    std::uint32_t best_slot = 0;
    for (std::size_t c = 0; c < children.size(); ++c)
      for (std::uint32_t s = 0; s < kCwbvhArity; ++s)
        if (!child_done[c] && !slot_taken[s] && !(cost[c][s] >= best)) {  // `!(>=)`: a NaN centre still gets a slot
          best = cost[c][s];
          best_child = c;
          best_slot = s;
        }
    child_done[best_child] = slot_taken[best_slot] = true;
    slot_of[best_child] = best_slot;
  }
  return slot_of;
}

void set_byte(std::uint32_t* words, std::uint32_t first_word, std::uint32_t byte, std::uint32_t value) {
  words[first_word + byte / 4] |= value << (8u * (byte % 4));
}

}  // namespace

Cwbvh encode_cwbvh(const WideBvh& bvh) {
  if (bvh.arity != kCwbvhArity)
    throw Error("the CWBVH is 8-wide: it encodes an arity-8 tree, not arity " + std::to_string(bvh.arity));
  const auto started = std::chrono::steady_clock::now();
  Cwbvh out;
  out.triangles.reserve(bvh.triangles.size());
  out.triangle_ids.reserve(bvh.triangles.size());
  std::deque<Job> queue;
  out.nodes.assign(gpu::kCwbvhNodeWords, 0u);
  queue.push_back({0, children_of(bvh, 0, out)});
  while (!queue.empty()) {
    const Job job = std::move(queue.front());
    queue.pop_front();
    const std::vector<Child>& children = job.children;
    const std::array<std::uint32_t, kCwbvhArity> slot_of = assign_slots(children);
    std::array<int, kCwbvhArity> child_in_slot;
    child_in_slot.fill(-1);
    for (std::size_t c = 0; c < children.size(); ++c) child_in_slot[slot_of[c]] = static_cast<int>(c);

    std::uint32_t w[gpu::kCwbvhNodeWords] = {};
    w[gpu::kCwbvhChildBaseWord] = out.node_count();
    w[gpu::kCwbvhTriangleBaseWord] = static_cast<std::uint32_t>(out.triangles.size());
    std::uint32_t imask = 0, triangle_offset = 0;
    for (std::uint32_t s = 0; s < kCwbvhArity; ++s) {
      if (child_in_slot[s] < 0) continue;
      const Child& c = children[child_in_slot[s]];
      std::uint32_t meta = 0;
      if (c.kind == Child::Kind::kLeaf) {
        meta = (((1u << c.count) - 1u) << gpu::kCwbvhMetaCountShift) | triangle_offset;
        triangle_offset += c.count;
        ++out.leaf_slot_histogram[c.count];
        for (std::uint32_t t = c.first; t < c.first + c.count; ++t) {
          out.triangles.push_back(bvh.triangles[t]);
          out.triangle_ids.push_back(bvh.triangle_ids[t]);
        }
      } else {
        meta = gpu::kCwbvhMetaInternal + s;
        imask |= 1u << s;
        const std::uint32_t index = out.node_count();
        out.nodes.resize(out.nodes.size() + gpu::kCwbvhNodeWords, 0u);
        std::vector<Child> grandchildren;
        if (c.kind == Child::Kind::kNode) grandchildren = children_of(bvh, c.wide_node, out);
        else append_leaf_parts(bvh, c.first, c.count, grandchildren);
        queue.push_back({index, std::move(grandchildren)});
      }
      set_byte(w, gpu::kCwbvhMetaWord, s, meta);
    }
    w[gpu::kCwbvhInfoWord] = imask << gpu::kCwbvhImaskShift;
    for (std::uint32_t a = 0; a < 3; ++a) {
      std::array<float, kCwbvhArity> lo{}, hi{};
      for (std::size_t c = 0; c < children.size(); ++c)
        lo[c] = (&children[c].box.min_x)[a], hi[c] = (&children[c].box.max_x)[a];
      const float origin = *std::min_element(lo.begin(), lo.begin() + children.size());
      const float top = *std::max_element(hi.begin(), hi.begin() + children.size());
      const QuantizedAxis axis = quantize_axis(std::span(lo).first(children.size()),
                                               std::span(hi).first(children.size()), origin, top, job.index);
      w[gpu::kCwbvhOriginWord + a] = std::bit_cast<std::uint32_t>(origin);
      w[gpu::kCwbvhInfoWord] |= axis.exponent << (gpu::kQuantizedExponentShift * a);
      for (std::size_t c = 0; c < children.size(); ++c) {
        set_byte(w, gpu::kCwbvhPlaneWord + gpu::kCwbvhPlaneWords * a, slot_of[c], axis.lo[c]);
        set_byte(w, gpu::kCwbvhPlaneWord + gpu::kCwbvhPlaneWords * (3 + a), slot_of[c], axis.hi[c]);
      }
    }
    std::copy(std::begin(w), std::end(w), out.nodes.begin() + std::size_t{job.index} * gpu::kCwbvhNodeWords);
  }
  out.encode_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - started).count();
  return out;
}

std::optional<std::string> cwbvh_difference(const Cwbvh& reference, const DeviceCwbvh& device) {
  const CwbvhCounts want = reference.counts(), got = device.counts();
  auto differs = [](const char* what, std::uint64_t a, std::uint64_t b) -> std::optional<std::string> {
    if (a == b) return std::nullopt;
    return std::string(what) + ": device " + std::to_string(b) + ", host " + std::to_string(a);
  };
  for (const auto& difference :
       {differs("node count", want.node_count, got.node_count),
        differs("triangle count", want.triangle_count, got.triangle_count),
        differs("leaves split into slots", want.leaves_split_into_slots, got.leaves_split_into_slots),
        differs("leaves split into nodes", want.leaves_split_into_nodes, got.leaves_split_into_nodes)})
    if (difference) return "CWBVH " + *difference;
  for (std::uint32_t k = 0; k <= kCwbvhMaxLeafTriangles; ++k)
    if (want.leaf_slot_histogram[k] != got.leaf_slot_histogram[k])
      return "CWBVH leaf slots of " + std::to_string(k) + " triangles: device " +
             std::to_string(got.leaf_slot_histogram[k]) + ", host " + std::to_string(want.leaf_slot_histogram[k]);
  const std::vector<std::uint32_t> nodes = device.download_nodes(got.node_count);
  for (std::size_t i = 0; i < nodes.size(); ++i)
    if (nodes[i] != reference.nodes[i])
      return "CWBVH node " + std::to_string(i / gpu::kCwbvhNodeWords) + " word " +
             std::to_string(i % gpu::kCwbvhNodeWords) + ": device " + std::to_string(nodes[i]) + ", host " +
             std::to_string(reference.nodes[i]);
  const auto ids = device.triangle_ids->download_vector<std::uint32_t>(got.triangle_count);
  const auto triangles = device.triangles->download_vector<gpu::Triangle>(got.triangle_count);
  for (std::size_t t = 0; t < ids.size(); ++t) {
    if (ids[t] != reference.triangle_ids[t])
      return "CWBVH triangle " + std::to_string(t) + ": device id " + std::to_string(ids[t]) + ", host " +
             std::to_string(reference.triangle_ids[t]);
    if (std::memcmp(&triangles[t], &reference.triangles[t], sizeof(gpu::Triangle)) != 0)
      return "CWBVH triangle " + std::to_string(t) + ": vertices differ";
  }
  return std::nullopt;
}

std::uint32_t cwbvh_meta(std::span<const std::uint32_t> nodes, std::uint32_t node, std::uint32_t slot) {
  return (nodes[std::size_t{node} * gpu::kCwbvhNodeWords + gpu::kCwbvhMetaWord + slot / 4] >> (8u * (slot % 4))) &
         0xFFu;
}

gpu::Aabb decode_cwbvh_box(std::span<const std::uint32_t> nodes, std::uint32_t node, std::uint32_t slot) {
  const auto w = nodes.subspan(std::size_t{node} * gpu::kCwbvhNodeWords, gpu::kCwbvhNodeWords);
  std::array<float, 6> planes{};
  for (std::uint32_t i = 0; i < 6; ++i) {
    const std::uint32_t a = i % 3;
    const std::uint32_t word = gpu::kCwbvhPlaneWord + gpu::kCwbvhPlaneWords * i + slot / 4;
    const std::uint32_t q = (w[word] >> (8u * (slot % 4))) & 0xFFu;
    const std::uint32_t exponent = (w[gpu::kCwbvhInfoWord] >> (gpu::kQuantizedExponentShift * a)) & 0xFFu;
    planes[i] = decode(q, step_of(exponent), std::bit_cast<float>(w[gpu::kCwbvhOriginWord + a]));
  }
  return {planes[0], planes[1], planes[2], planes[3], planes[4], planes[5]};
}

CwbvhCounts Cwbvh::counts() const {
  return {node_count(), static_cast<std::uint32_t>(triangles.size()), leaves_split_into_slots, leaves_split_into_nodes,
          leaf_slot_histogram};
}

nlohmann::ordered_json to_json(const CwbvhCounts& c) {
  return {{"node_size_bytes", 4 * gpu::kCwbvhNodeWords},
          {"internal_nodes", c.node_count},
          {"node_bytes", std::uint64_t{c.node_count} * 4 * gpu::kCwbvhNodeWords},
          {"triangle_bytes", std::uint64_t{c.triangle_count} * sizeof(gpu::Triangle)},
          {"leaf_slot_histogram", c.leaf_slot_histogram},
          {"leaves_split_into_slots", c.leaves_split_into_slots},
          {"leaves_split_into_nodes", c.leaves_split_into_nodes},
          {"slot_assignment", "greedy"}};
}

}  // namespace wbvh
