// The device build equals the CPU reference, stage by stage, node for node.
#include "bvh/device_build.h"

#include <gtest/gtest.h>

#include <cstring>
#include <string>
#include <vector>

#include "../../tests/device_suite.h"
#include "../../tests/procedural_meshes.h"
#include "bvh/check.h"
#include "bvh/cpu/reference.h"
#include "device/context.h"

namespace wbvh {
namespace {

struct NamedMesh {
  std::string name;
  std::vector<gpu::Triangle> triangles;
};

std::vector<NamedMesh> small_meshes() {
  std::vector<NamedMesh> meshes;
  for (std::size_t n : {1, 2, 3, 17}) meshes.push_back({"random" + std::to_string(n), test::random_triangles(n, n)});
  meshes.push_back({"coincident", test::coincident_triangles(100)});
  meshes.push_back({"degenerate", test::degenerate_triangles(300, 7)});
  meshes.push_back({"flat", test::flat_triangles(500, 8)});
  meshes.push_back({"slivers", test::sliver_triangles(500, 9)});
  meshes.push_back({"random10k", test::random_triangles(10000, 10)});
  return meshes;
}

bool same_bits(const void* a, const void* b, std::size_t bytes) { return std::memcmp(a, b, bytes) == 0; }

// Exact equality (floats compared as values, so -0 == +0).
void expect_same_boxes(const gpu::BinaryNode& a, const gpu::BinaryNode& b, const std::string& where) {
  EXPECT_TRUE(a.min_x == b.min_x && a.min_y == b.min_y && a.min_z == b.min_z && a.max_x == b.max_x &&
              a.max_y == b.max_y && a.max_z == b.max_z)
      << where;
}

void expect_equal(const DeviceBuildResult& device, const cpu::BuildOutput& cpu, const std::string& label) {
  ASSERT_EQ(device.morton->codes, cpu.morton.codes) << label << ": morton codes";
  ASSERT_EQ(device.sort->order, cpu.sort.order) << label << ": sorted order";
  const BinaryBvh& db = *device.binary;
  ASSERT_EQ(db.root, cpu.binary.root) << label;
  ASSERT_EQ(db.ploc_iterations, cpu.binary.ploc_iterations) << label;
  ASSERT_EQ(db.nodes.size(), cpu.binary.nodes.size()) << label;
  for (std::size_t i = 0; i < db.nodes.size(); ++i) {
    ASSERT_EQ(db.nodes[i].left, cpu.binary.nodes[i].left) << label << ": binary node " << i;
    ASSERT_EQ(db.nodes[i].right, cpu.binary.nodes[i].right) << label << ": binary node " << i;
    expect_same_boxes(db.nodes[i], cpu.binary.nodes[i], label + ": binary node " + std::to_string(i));
  }
  ASSERT_EQ(device.collapse->collapsible, cpu.collapse.collapsible) << label;
  ASSERT_EQ(device.collapse->prim_count, cpu.collapse.prim_count) << label;
  ASSERT_EQ(device.collapse->cost, cpu.collapse.cost) << label;
  const WideBvh wide = device.bvh.download();
  ASSERT_EQ(wide.node_count, cpu.wide.node_count) << label;
  // Header and reference words exactly; box words as float values (a zero's
  // sign may depend on the operand order of min/max).
  ASSERT_EQ(wide.nodes.size(), cpu.wide.nodes.size()) << label;
  const std::uint32_t words = gpu::wide_node_words(wide.arity);
  for (std::size_t i = 0; i < wide.nodes.size(); ++i) {
    const std::uint32_t word = i % words;
    const bool box_word =
        word >= gpu::kWideHeaderWords && (word - gpu::kWideHeaderWords) % gpu::kWideChildWords < gpu::kChildRefWord;
    float a, b;
    std::memcpy(&a, &wide.nodes[i], 4);
    std::memcpy(&b, &cpu.wide.nodes[i], 4);
    ASSERT_TRUE(box_word ? a == b : wide.nodes[i] == cpu.wide.nodes[i])
        << label << ": wide node " << i / words << " word " << word;
  }
  ASSERT_EQ(wide.triangle_ids, cpu.wide.triangle_ids) << label;
  ASSERT_TRUE(same_bits(wide.triangles.data(), cpu.wide.triangles.data(), wide.triangles.size() * sizeof(gpu::Triangle)))
      << label;
}

class DeviceBuild : public test::DeviceSuite<DeviceBuild> {
 protected:
  void run(const std::vector<gpu::Triangle>& triangles, const BuildConfig& config, const std::string& label,
           DeviceLoop loop = DeviceLoop::kAuto) {
    expect_device_build_equals(triangles, config, cpu::build(triangles, config), label, loop);
  }
  void expect_device_build_equals(const std::vector<gpu::Triangle>& triangles, const BuildConfig& config,
                                  const cpu::BuildOutput& cpu, const std::string& label,
                                  DeviceLoop loop = DeviceLoop::kAuto) {
    const auto device =
        build_on_device(*context_, *pipelines_, triangles, config, {.keep_intermediates = true, .loop = loop});
    expect_equal(device, cpu, label);
    const auto violation = check_wide_bvh(device.bvh.download(), triangles, config.max_leaf_size);
    EXPECT_FALSE(violation) << label << ": " << *violation;
    EXPECT_EQ(validation_message_count(), 0u) << label;
  }
  // Both builders x arity 2/4/6/8 x c_t 1..6, stopping at the first mismatch. The reference's
  // binary tree depends on the builder alone: built once per builder, collapsed and widened
  // per configuration.
  void run_every_config(const std::vector<gpu::Triangle>& triangles, const std::string& name) {
    for (Builder builder : {Builder::kPloc, Builder::kLbvh}) {
      BuildConfig config;
      config.builder = builder;
      cpu::BuildOutput cpu = cpu::build(triangles, config);
      for (std::uint32_t arity : {2u, 4u, 6u, 8u})
        for (float ct : {1.f, 2.f, 3.f, 4.f, 5.f, 6.f}) {
          config.arity = arity;
          config.ct = ct;
          cpu.collapse = cpu::collapse(cpu.binary, config.ct, config.ci, config.max_leaf_size);
          cpu.wide = cpu::widen(cpu.binary, cpu.collapse, triangles, config.arity);
          expect_device_build_equals(
              triangles, config, cpu,
              name + " " + to_string(builder) + " k=" + std::to_string(arity) + " ct=" + std::to_string(int(ct)));
          if (HasFatalFailure()) return;
        }
    }
  }
};

TEST_F(DeviceBuild, EqualsCpuReferenceForEveryArityCtAndBuilder) {
  for (const auto& mesh : small_meshes()) {
    run_every_config(mesh.triangles, mesh.name);
    if (HasFatalFailure()) return;
  }
}

TEST_F(DeviceBuild, EqualsCpuReferenceAt100kTriangles) {
  run_every_config(test::random_triangles(100000, 100), "random100k");
}

// The build's sort in both shapes (auto picks one per device type).
TEST_F(DeviceBuild, BothRadixShapesEqualCpuReference) {
  const auto triangles = test::random_triangles(30000, 30);
  const BuildConfig config;
  const auto cpu = cpu::build(triangles, config);
  for (RadixShape shape : {RadixShape::kTiles, RadixShape::kChunks}) {
    const auto device =
        build_on_device(*context_, *pipelines_, triangles, config, {.keep_intermediates = true, .radix_shape = shape});
    EXPECT_EQ(device.radix_shape, shape);
    expect_equal(device, cpu, "radix shape " + to_string(shape));
    EXPECT_EQ(device.activity.at("total").host_syncs, 2u);
  }
}

TEST_F(DeviceBuild, PlocRadiusChangesTheTreeAndStillMatches) {
  const auto triangles = test::random_triangles(5000, 5);
  BuildConfig config;
  config.ploc_radius = 2;
  run(triangles, config, "radius 2");
  const auto narrow = cpu::build(triangles, config);
  config.ploc_radius = 64;
  run(triangles, config, "radius 64");
  EXPECT_NE(narrow.binary.ploc_iterations, cpu::build(triangles, config).binary.ploc_iterations);
}

TEST_F(DeviceBuild, TreeletSizesChangeTheTreeAndStillMatch) {
  const auto triangles = test::random_triangles(5000, 6);
  for (DeviceLoop loop : {DeviceLoop::kPersistent, DeviceLoop::kRecorded})
    for (std::uint32_t leaves : {3u, 5u, 6u, 7u})
      for (std::uint32_t min_triangles : {1u, 8u}) {
        BuildConfig config;
        config.treelet_leaves = leaves;
        config.treelet_min_triangles = min_triangles;
        run(triangles, config,
            "treelet " + std::to_string(leaves) + " from " + std::to_string(min_triangles) + " " + to_string(loop),
            loop);
        if (HasFatalFailure()) return;
      }
  // The subgroup barriers that GPUs need (and CPU drivers skip) give the same tree.
  for (std::uint32_t leaves : {4u, 7u}) {
    BuildConfig config;
    config.treelet_leaves = leaves;
    expect_equal(build_on_device(*context_, *pipelines_, triangles, config,
                                 {.keep_intermediates = true, .treelet_barriers = true}),
                 cpu::build(triangles, config), "treelet " + std::to_string(leaves) + " with subgroup barriers");
  }
  // Recorded in batches: it runs behind the batch in which PLOC++ ends.
  BuildConfig config;
  config.treelet_leaves = 7;
  expect_equal(build_on_device(*context_, *pipelines_, triangles, config,
                               {.keep_intermediates = true, .loop = DeviceLoop::kRecorded, .batch_iterations = 5}),
               cpu::build(triangles, config), "treelet 7, batches of 5 iterations");
  config.treelet_leaves = 0;
  const auto plain = cpu::build(triangles, config).binary;
  config.treelet_leaves = 7;
  const auto restructured = cpu::build(triangles, config).binary;
  EXPECT_EQ(plain.ploc_iterations, restructured.ploc_iterations);
  std::size_t moved = 0;
  for (std::size_t i = plain.leaf_count; i < plain.nodes.size(); ++i)
    moved += plain.nodes[i].left != restructured.nodes[i].left || plain.nodes[i].right != restructured.nodes[i].right;
  EXPECT_GT(moved, 0u);
}

// Both device loops (bvh/README.md) build the reference's tree; the tests
// above run the default one.
TEST_F(DeviceBuild, PersistentAndRecordedLoopsEqualCpuReference) {
  for (const auto& mesh : small_meshes())
    for (DeviceLoop loop : {DeviceLoop::kPersistent, DeviceLoop::kRecorded})
      for (std::uint32_t arity : {2u, 8u}) {
        BuildConfig config;
        config.arity = arity;
        run(mesh.triangles, config, mesh.name + " " + to_string(loop) + " k=" + std::to_string(arity), loop);
        if (HasFatalFailure()) return;
      }
}

// Trees that need more iterations or levels than a batch holds go on in
// further batches, one more host wait each, to the same tree.
TEST_F(DeviceBuild, RecordedLoopContinuesPastItsBatches) {
  const auto triangles = test::random_triangles(5000, 11);
  BuildConfig config;
  config.arity = 4;
  const auto cpu = cpu::build(triangles, config);
  const auto device = build_on_device(*context_, *pipelines_, triangles, config,
                                      {.keep_intermediates = true, .loop = DeviceLoop::kRecorded,
                                       .batch_iterations = 5, .batch_levels = 2});
  expect_equal(device, cpu, "batches of 5 iterations and 2 levels");
  const std::uint64_t batches = (device.ploc_iterations + 4) / 5 + device.widen_levels / 2 + 1;
  EXPECT_GE(device.activity.at("total").host_syncs, batches - 1);
  EXPECT_GT(device.ploc_iterations, 10u);
}

// The host waits twice per build, whatever the triangle count: once for the
// openable count, once at the end; no readback inside the loops.
TEST_F(DeviceBuild, HostWaitsTwicePerBuild) {
  for (DeviceLoop loop : {DeviceLoop::kPersistent, DeviceLoop::kRecorded})
    for (std::size_t n : {1000u, 100000u}) {
      const auto device = build_on_device(*context_, *pipelines_, test::random_triangles(n, 3), BuildConfig{},
                                          {.loop = loop});
      EXPECT_EQ(device.loop, loop);
      EXPECT_EQ(device.activity.at("total").host_syncs, 2u) << to_string(loop) << " " << n;
      EXPECT_EQ(device.activity.at("ploc").host_syncs, 1u) << to_string(loop) << " " << n;
      EXPECT_EQ(device.persistent.count("ploc"), loop == DeviceLoop::kPersistent ? 1u : 0u);
      EXPECT_GT(device.activity.at("total").dispatches, 0u);
    }
}

TEST_F(DeviceBuild, CoincidentTrianglesNeedFewIterations) {
  const auto device = build_on_device(*context_, *pipelines_, test::coincident_triangles(4096), BuildConfig{});
  EXPECT_LE(device.ploc_iterations, 16u);  // halving: log2(4096) + a few
}

}  // namespace
}  // namespace wbvh
