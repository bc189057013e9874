#include "params/build_config.h"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>

#include "common/error.h"

namespace wbvh {
namespace {

std::string error_of(const std::function<void(BuildConfig&)>& change) {
  BuildConfig config;
  change(config);
  try {
    validate(config);
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

TEST(BuildConfig, DefaultsAreValid) { EXPECT_NO_THROW(validate(BuildConfig{})); }

TEST(BuildConfig, ErrorsNameTheField) {
  EXPECT_EQ(error_of([](BuildConfig& c) { c.arity = 5; }), "--arity 5: must be 2, 4, 6 or 8");
  EXPECT_EQ(error_of([](BuildConfig& c) { c.ct = 0; }), "--ct 0: must be a finite number > 0");
  EXPECT_EQ(error_of([](BuildConfig& c) { c.ci = -1.5f; }),
            "--ci -1.5: must be a finite number > 0");
  EXPECT_EQ(error_of([](BuildConfig& c) { c.ci = NAN; }).substr(0, 5), "--ci ");
  EXPECT_EQ(error_of([](BuildConfig& c) { c.ploc_radius = 0; }),
            "--ploc-radius 0: must be between 1 and 64");
  EXPECT_EQ(error_of([](BuildConfig& c) { c.ploc_radius = 65; }),
            "--ploc-radius 65: must be between 1 and 64");
  EXPECT_EQ(error_of([](BuildConfig& c) { c.ploc_radius = 64; }), "");
  EXPECT_EQ(error_of([](BuildConfig& c) { c.max_leaf_size = 16; }),
            "--max-leaf-size 16: must be between 1 and 15");
  EXPECT_EQ(error_of([](BuildConfig& c) { c.max_leaf_size = 0; }),
            "--max-leaf-size 0: must be between 1 and 15");
  // A treelet of 1 or 2 entries has one topology: refused, not taken as 0.
  EXPECT_EQ(error_of([](BuildConfig& c) { c.treelet_leaves = 2; }),
            "--treelet-leaves 2: must be 0, 3, 4, 5, 6 or 7");
  EXPECT_EQ(error_of([](BuildConfig& c) { c.treelet_leaves = 8; }),
            "--treelet-leaves 8: must be 0, 3, 4, 5, 6 or 7");
  for (std::uint32_t leaves : {0u, 3u, 7u}) EXPECT_EQ(error_of([&](BuildConfig& c) { c.treelet_leaves = leaves; }), "");
  EXPECT_EQ(error_of([](BuildConfig& c) { c.treelet_min_triangles = 0; }).substr(0, 28),
            "--treelet-min-triangles 0: m");
  for (std::uint32_t arity : {2u, 4u, 6u, 8u}) {
    EXPECT_EQ(error_of([&](BuildConfig& c) { c.arity = arity; }), "");
  }
}

TEST(BuildConfig, BuilderNames) {
  for (Builder b : {Builder::kPloc, Builder::kLbvh}) {
    EXPECT_EQ(builder_from_string(to_string(b)), b);
  }
  EXPECT_THROW(builder_from_string("sah"), Error);
}

}  // namespace
}  // namespace wbvh
