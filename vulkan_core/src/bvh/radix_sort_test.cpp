// The device radix sort, in both shapes, equals std::stable_sort of the same
// keys, at counts around the block boundaries and on keys that repeat. Run under every CPU
// driver setting by tests/test_radix_sort_driver_settings.py.
#include "bvh/radix_sort.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <numeric>
#include <random>
#include <string>
#include <vector>

#include "../../tests/device_suite.h"
#include "bvh/params.h"
#include "device/context.h"

namespace wbvh {
namespace {

class RadixSortTest : public test::DeviceSuite<RadixSortTest> {
 protected:

  // Sorts (key, index) on the device and on the host and expects the same
  // keys and values (the values show the order of equal keys).
  void expect_stable_sort(const std::vector<std::uint32_t>& keys, const std::string& label) {
    const auto n = static_cast<std::uint32_t>(keys.size());
    std::vector<std::uint32_t> values(n);
    std::iota(values.begin(), values.end(), 0u);
    std::vector<std::uint32_t> expected_values = values;
    std::stable_sort(expected_values.begin(), expected_values.end(),
                     [&](std::uint32_t a, std::uint32_t b) { return keys[a] < keys[b]; });
    std::vector<std::uint32_t> expected_keys(n);
    for (std::uint32_t i = 0; i < n; ++i) expected_keys[i] = keys[expected_values[i]];

    for (RadixShape shape : {RadixShape::kTiles, RadixShape::kChunks}) {
      sort_and_compare(keys, values, expected_keys, expected_values, shape, label + " " + to_string(shape));
      if (HasFailure()) return;
    }
  }

  void sort_and_compare(const std::vector<std::uint32_t>& keys, const std::vector<std::uint32_t>& values,
                        const std::vector<std::uint32_t>& expected_keys,
                        const std::vector<std::uint32_t>& expected_values, RadixShape shape, const std::string& label) {
    const auto n = static_cast<std::uint32_t>(keys.size());
    const std::uint64_t bytes = std::max<std::uint64_t>(4, std::uint64_t(n) * 4);
    Buffer key_buffer(*context_, bytes, "keys"), value_buffer(*context_, bytes, "values");
    Buffer key_scratch(*context_, bytes, "key scratch"), value_scratch(*context_, bytes, "value scratch");
    // The scratch starts as garbage a sort must not read.
    key_scratch.upload(std::vector<std::uint32_t>(bytes / 4, 0xDEADBEEFu).data(), bytes);
    if (n > 0) {
      key_buffer.upload(keys.data(), std::uint64_t(n) * 4);
      value_buffer.upload(values.data(), std::uint64_t(n) * 4);
    }
    RadixSort sort(*context_, *pipelines_, n, shape);
    ASSERT_EQ(sort.shape(), shape);
    Commands commands(*context_);
    sort.record(commands, key_buffer, value_buffer, key_scratch, value_scratch, n);
    commands.barrier();
    commands.submit_and_wait("radix sort test");
    if (n > 0) {
      EXPECT_EQ(key_buffer.download_vector<std::uint32_t>(n), expected_keys) << label << ": keys";
      EXPECT_EQ(value_buffer.download_vector<std::uint32_t>(n), expected_values) << label << ": order";
    }
    EXPECT_EQ(validation_message_count(), 0u) << label;
  }
};

std::vector<std::uint32_t> random_keys(std::uint32_t n, std::uint32_t modulo, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::vector<std::uint32_t> keys(n);
  for (auto& k : keys) k = modulo == 0 ? rng() : rng() % modulo;
  return keys;
}

constexpr std::uint32_t kTile = WBVH_RADIX_TILE;
static_assert(WBVH_RADIX_TILE % 1024 == 0, "the counts below also straddle the 1024-key chunks");

TEST_F(RadixSortTest, EqualsStableSortAroundTileBoundaries) {
  for (std::uint32_t n : {0u, 1u, 2u, 31u, kTile - 1, kTile, kTile + 1, 2 * kTile - 1, 2 * kTile + 7, 7 * kTile + 3}) {
    expect_stable_sort(random_keys(n, 0, n), "random n=" + std::to_string(n));
    if (HasFatalFailure()) return;
  }
}

TEST_F(RadixSortTest, IsStableOnRepeatedKeys) {
  for (std::uint32_t n : {kTile - 1, kTile + 1, 5 * kTile + 11}) {
    expect_stable_sort(std::vector<std::uint32_t>(n, 0x12345678u), "one key n=" + std::to_string(n));
    expect_stable_sort(random_keys(n, 3, n), "three keys n=" + std::to_string(n));
    // Keys that differ only in their top digit: three passes see them equal.
    auto top = random_keys(n, 4, n + 1);
    for (auto& k : top) k <<= 24;
    expect_stable_sort(top, "top digit n=" + std::to_string(n));
    if (HasFatalFailure()) return;
  }
}

TEST_F(RadixSortTest, EqualsStableSortOnLargeInputs) {
  expect_stable_sort(random_keys(300001, 0, 3), "random 300001");
  std::vector<std::uint32_t> descending(200003);
  for (std::uint32_t i = 0; i < descending.size(); ++i) descending[i] = (200003 - i) / 5;
  expect_stable_sort(descending, "descending with repeats 200003");
  // Morton-like 30-bit keys, the build's.
  expect_stable_sort(random_keys(250000, 1u << 30, 4), "30-bit 250000");
}

TEST_F(RadixSortTest, AutoSortsInChunksOnCpuDriversOnly) {
  const bool cpu_driver = context_->properties().deviceType == VK_PHYSICAL_DEVICE_TYPE_CPU;
  EXPECT_EQ(RadixSort(*context_, *pipelines_, 10).shape(), cpu_driver ? RadixShape::kChunks : RadixShape::kTiles);
}

}  // namespace
}  // namespace wbvh
