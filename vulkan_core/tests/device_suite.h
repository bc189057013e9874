#pragma once
// A gtest suite whose tests share one validated Vulkan context and pipeline cache (creating
// a context per test costs more than most tests take). Derive as
// `class MySuite : public test::DeviceSuite<MySuite>`; each suite gets its own context.
// Header-only, included by its path relative to the including test file.
#include <gtest/gtest.h>

#include "device/context.h"
#include "device/pipeline.h"

namespace wbvh::test {

template <class Suite>
class DeviceSuite : public ::testing::Test {
 protected:
  static constexpr double kFenceTimeoutS = 60.0;  // a hung kernel fails its test, not the run

  static void SetUpTestSuite() {
    ContextConfig config;
    config.validate = true;
    config.timeout_s = kFenceTimeoutS;
    context_ = new Context(config);
    pipelines_ = new PipelineCache(*context_);
  }
  static void TearDownTestSuite() {
    delete pipelines_;
    pipelines_ = nullptr;
    delete context_;
    context_ = nullptr;
  }

  static inline Context* context_ = nullptr;
  static inline PipelineCache* pipelines_ = nullptr;
};

}  // namespace wbvh::test
