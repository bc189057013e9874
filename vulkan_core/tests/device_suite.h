#pragma once
// A gtest suite whose tests share one validated Vulkan context and pipeline cache (creating
// a context per test costs more than most tests take). Derive as
// `class MySuite : public test::DeviceSuite<MySuite>`; each suite gets its own context.
// Header-only, included by its path relative to the including test file.
#include <gtest/gtest.h>

#include "device/context.h"
#include "device/pipeline.h"

namespace wbvh::test {

// Every fence wait of the device tests. CPU drivers compile a kernel at its first dispatch,
// inside the fence wait: on a cold shader cache, with validation and ASan, the first build
// (PLOC++ with its treelet restructuring) took over 60 s on a 2-vCPU VM. A hung kernel still
// ends the run within this.
inline constexpr double kFenceTimeoutS = 180.0;

template <class Suite>
class DeviceSuite : public ::testing::Test {
 protected:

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
