// The device CWBVH encoder (bvh/cwbvh_encode.h) makes the host encoder's
// nodes, triangle order and counts, bit for bit (nodes/cwbvh.cpp is the
// reference), inside the device build and on hand-built trees.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

#include "../../tests/device_suite.h"
#include "../../tests/procedural_meshes.h"
#include "bvh/cwbvh_encode.h"
#include "bvh/device_build.h"
#include "bvh/params.h"
#include "common/error.h"
#include "device/commands.h"
#include "device/context.h"
#include "nodes/cwbvh.h"

namespace wbvh {
namespace {

struct NamedMesh {
  std::string name;
  std::vector<gpu::Triangle> triangles;
};

std::vector<gpu::Triangle> scaled(std::vector<gpu::Triangle> mesh, float scale, float offset) {
  for (gpu::Triangle& t : mesh)
    for (float* v = &t.v0x; v < &t.v0x + 9; ++v) *v = *v * scale + offset;
  return mesh;
}

// Triangles on the coordinate planes through the origin, their vertices
// mixing +0 and -0: the boxes' zeros keep the sign the host's min/max pick.
std::vector<gpu::Triangle> signed_zero_triangles(std::size_t count) {
  std::vector<gpu::Triangle> mesh = test::random_triangles(count, 21, 0.3f);
  for (std::size_t i = 0; i < mesh.size(); ++i) {
    float* v = &mesh[i].v0x;
    for (int k = 0; k < 9; ++k) v[k] -= 0.5f;
    const int axis = static_cast<int>(i % 3);
    for (int k = 0; k < 3; ++k) v[3 * k + axis] = ((i + k) % 2) ? -0.0f : 0.0f;
  }
  return mesh;
}

std::vector<NamedMesh> meshes() {
  std::vector<NamedMesh> m;
  for (std::size_t n : {1, 2, 3, 17, 200}) m.push_back({"random" + std::to_string(n), test::random_triangles(n, n)});
  m.push_back({"random20k", test::random_triangles(20000, 4)});
  m.push_back({"coincident", test::coincident_triangles(3000)});  // flat-free but zero-extent: every box the same
  m.push_back({"degenerate", test::degenerate_triangles(2000, 7)});
  m.push_back({"flat", test::flat_triangles(2000, 8)});
  m.push_back({"slivers", test::sliver_triangles(2000, 9)});
  m.push_back({"signed zeros", signed_zero_triangles(2000)});
  m.push_back({"far from the origin", scaled(test::random_triangles(2000, 17, 0.001f), 3.0f, 1.0e5f)});
  m.push_back({"huge", scaled(test::random_triangles(2000, 18), 1.0e37f, -5.0e36f)});
  m.push_back({"tiny", scaled(test::random_triangles(2000, 19), 1.0e-30f, 1.0e-31f)});
  return m;
}

class CwbvhDevice : public test::DeviceSuite<CwbvhDevice> {
 protected:
  // Builds `mesh` with the encoder in the build and compares its CWBVH with
  // the host encoder's of the same (downloaded) tree.
  // Returns the host encoding, for the callers' checks that a case is the one named.
  Cwbvh expect_host_encoding(const std::vector<gpu::Triangle>& mesh, const BuildConfig& config,
                             const DeviceBuildOptions& options, const std::string& label) {
    DeviceBuildOptions encoded = options;
    encoded.encode_cwbvh = true;
    const DeviceBuildResult device = build_on_device(*context_, *pipelines_, mesh, config, encoded);
    EXPECT_TRUE(device.cwbvh) << label;
    if (!device.cwbvh) return {};
    Cwbvh host = encode_cwbvh(device.bvh.download());
    const auto difference = cwbvh_difference(host, *device.cwbvh);
    EXPECT_FALSE(difference) << label << ": " << *difference;
    EXPECT_TRUE(device.stage_ms.contains("cwbvh_encode")) << label;
    EXPECT_EQ(device.activity.at("cwbvh_encode").host_syncs, 0u) << label;
    EXPECT_GT(device.activity.at("cwbvh_encode").dispatches, 0u) << label;
    EXPECT_EQ(validation_message_count(), 0u) << label;
    return host;
  }
  // The encoder alone on a tree uploaded from the host.
  DeviceCwbvh encode_uploaded(const WideBvh& wide, DeviceLoop loop) {
    Buffer nodes(*context_, wide.nodes.size() * 4, "wide nodes");
    Buffer triangles(*context_, wide.triangles.size() * sizeof(gpu::Triangle), "triangles");
    Buffer ids(*context_, wide.triangle_ids.size() * 4, "ids");
    Buffer widen_globals(*context_, WBVH_PG_LOOKBACK * 4, "widen globals");  // zero: the conversion has ended
    nodes.upload(std::span<const std::uint32_t>(wide.nodes));
    triangles.upload(std::span<const gpu::Triangle>(wide.triangles));
    ids.upload(std::span<const std::uint32_t>(wide.triangle_ids));
    const auto n = static_cast<std::uint32_t>(wide.triangles.size());
    const std::uint32_t capacity = wide.node_count + n / 4;
    const bool persistent = loop == DeviceLoop::kPersistent;
    CwbvhEncoder encoder(*context_, {wide.arity, n, &nodes, &triangles, &ids}, capacity,
                         {persistent, persistent ? 4u : 2u, persistent ? 1u << 20 : 0u, persistent ? 1u : 0u, 1});
    Commands commands(*context_);
    commands.fill(widen_globals, 0);
    commands.barrier();
    encoder.record(commands, *pipelines_, widen_globals, 8);
    commands.submit_and_wait("CWBVH encoder test");
    return encoder.take();
  }
};

TEST_F(CwbvhDevice, EqualsTheHostEncoderInEitherLoop) {
  std::uint32_t negative_zero_origins = 0;
  for (const NamedMesh& mesh : meshes())
    for (DeviceLoop loop : {DeviceLoop::kPersistent, DeviceLoop::kRecorded}) {
      const Cwbvh host =
          expect_host_encoding(mesh.triangles, {.arity = 8}, {.loop = loop}, mesh.name + " " + to_string(loop));
      if (HasFailure()) return;
      for (std::uint32_t node = 0; node < host.node_count(); ++node)
        for (std::uint32_t a = 0; a < 3; ++a)
          negative_zero_origins += host.nodes[node * gpu::kCwbvhNodeWords + gpu::kCwbvhOriginWord + a] == 0x80000000u;
    }
  EXPECT_GT(negative_zero_origins, 0u);  // the signed zeros are the case named
}

// Large leaves (c_t high, c_i low: up to 15 triangles), split into slots
// and into nodes of their own; the LBVH's tree too.
TEST_F(CwbvhDevice, EqualsTheHostEncoderWithLargeLeaves) {
  std::uint64_t into_slots = 0, into_nodes = 0;
  for (const NamedMesh& mesh : meshes())
    for (Builder builder : {Builder::kPloc, Builder::kLbvh}) {
      const BuildConfig config{.builder = builder, .arity = 8, .ct = 6.0f, .ci = 0.5f};
      const Cwbvh host =
          expect_host_encoding(mesh.triangles, config, {}, mesh.name + " " + to_string(builder) + " large leaves");
      if (HasFailure()) return;
      into_slots += host.leaves_split_into_slots;
      into_nodes += host.leaves_split_into_nodes;
    }
  EXPECT_GT(into_slots, 0u);
  EXPECT_GT(into_nodes, 0u);
}

// Recorded in small batches of wide levels, the encoder's dispatches follow
// each batch and run after the last one only.
TEST_F(CwbvhDevice, FollowsTheWideConversionsLastBatch) {
  expect_host_encoding(test::random_triangles(5000, 11), {.arity = 8},
                       {.loop = DeviceLoop::kRecorded, .batch_levels = 2}, "batches of 2 levels");
}

// Encoding adds no host wait to the build: twice, as without it.
TEST_F(CwbvhDevice, AddsNoHostWait) {
  const auto mesh = test::random_triangles(30000, 3);
  for (DeviceLoop loop : {DeviceLoop::kPersistent, DeviceLoop::kRecorded}) {
    const auto plain = build_on_device(*context_, *pipelines_, mesh, {.arity = 8}, {.loop = loop});
    const auto encoded = build_on_device(*context_, *pipelines_, mesh, {.arity = 8}, {.loop = loop, .encode_cwbvh = true});
    EXPECT_EQ(encoded.activity.at("total").host_syncs, plain.activity.at("total").host_syncs) << to_string(loop);
    EXPECT_EQ(encoded.activity.at("total").readbacks, plain.activity.at("total").readbacks) << to_string(loop);
    EXPECT_FALSE(plain.stage_ms.contains("cwbvh_encode"));
    EXPECT_GT(encoded.stage_ms.at("cwbvh_encode"), 0.0);
  }
}

// Hand-built one-node trees whose leaves split into slots and into a node
// of its own, encoded from uploaded buffers.
TEST_F(CwbvhDevice, EqualsTheHostEncoderOnHandBuiltTrees) {
  auto hand_built = [](std::uint32_t children, const std::vector<std::uint32_t>& sizes, float spread) {
    WideBvh w;
    w.arity = 8;
    w.node_count = 1;
    w.nodes.assign(gpu::wide_node_words(8), 0u);
    w.nodes[gpu::kWideCountWord] = children;
    for (std::uint32_t c = 0; c < children; ++c) {
      const float x = spread * float(c), y = spread * float(c % 3), z = -spread * float(c % 2);
      const auto first = static_cast<std::uint32_t>(w.triangles.size());
      gpu::Aabb box{x, y, z, x, y, z};
      for (std::uint32_t i = 0; i < sizes[c]; ++i) {
        const float d = spread * 0.01f * float(i);
        w.triangles.push_back({x, y + d, z, x + spread * 0.1f, y + d, z, x, y + d, z + spread * 0.1f});
        box.max_x = x + spread * 0.1f;
        box.max_y = y + d;
        box.max_z = z + spread * 0.1f;
      }
      std::uint32_t* slot = &w.nodes[gpu::kWideHeaderWords + c * gpu::kWideChildWords];
      std::memcpy(slot + gpu::kChildMinWord, &box.min_x, 12);
      std::memcpy(slot + gpu::kChildMaxWord, &box.max_x, 12);
      slot[gpu::kChildRefWord] = gpu::make_leaf_ref(first, sizes[c]);
    }
    for (std::uint32_t i = 0; i < w.triangles.size(); ++i) w.triangle_ids.push_back(i);
    return w;
  };
  const std::vector<std::pair<std::string, WideBvh>> trees{
      {"into slots", hand_built(4, {6, 6, 6, 6}, 1.0f)},
      {"into a node", hand_built(8, {15, 1, 1, 1, 1, 1, 1, 2}, 1.0f)},
      {"into nodes", hand_built(8, {15, 13, 6, 1, 1, 1, 1, 1}, 1.0f)},
      {"near float max", hand_built(8, {3, 3, 3, 3, 3, 3, 3, 3}, 4.0e37f)}};
  for (const auto& [name, tree] : trees)
    for (DeviceLoop loop : {DeviceLoop::kPersistent, DeviceLoop::kRecorded}) {
      const Cwbvh host = encode_cwbvh(tree);
      const auto difference = cwbvh_difference(host, encode_uploaded(tree, loop));
      EXPECT_FALSE(difference) << name << " " << to_string(loop) << ": " << *difference;
    }
  EXPECT_EQ(encode_cwbvh(trees[2].second).leaves_split_into_nodes, 3u);  // the case is the one named
}

// The comparison notices a different encoding.
TEST_F(CwbvhDevice, DifferenceNamesTheFirstMismatch) {
  const auto mesh = test::random_triangles(3000, 5);
  const DeviceBuildResult device = build_on_device(*context_, *pipelines_, mesh, {.arity = 8}, {.encode_cwbvh = true});
  Cwbvh host = encode_cwbvh(device.bvh.download());
  host.nodes[gpu::kCwbvhNodeWords + gpu::kCwbvhPlaneWord] ^= 1u;
  const auto difference = cwbvh_difference(host, *device.cwbvh);
  ASSERT_TRUE(difference);
  EXPECT_NE(difference->find("node 1 word " + std::to_string(gpu::kCwbvhPlaneWord)), std::string::npos) << *difference;
}

TEST_F(CwbvhDevice, RefusesOtherArities) {
  EXPECT_THROW(build_on_device(*context_, *pipelines_, test::random_triangles(100, 2), {.arity = 4},
                               {.encode_cwbvh = true}),
               Error);
}

}  // namespace
}  // namespace wbvh
