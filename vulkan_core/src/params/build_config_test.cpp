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
