#pragma once
#include "cli/command.h"
#include "device/context.h"
#include "device/pipeline.h"

namespace wbvh::cli {

// The device objects a subcommand works with, made from the global options.
struct DeviceSession {
  explicit DeviceSession(const GlobalOptions& global)
      : context({global.validate, global.device, global.timeout_s}), pipelines(context) {}
  Context context;
  PipelineCache pipelines;
};

}  // namespace wbvh::cli
