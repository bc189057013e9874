#pragma once
#include "cli/command.h"
#include "device/context.h"
#include "device/pipeline.h"

namespace wbvh::cli {

// The device objects a subcommand works with, made from the global options;
// `ray_query` enables the driver's ray tracing (--backend ray_query).
struct DeviceSession {
  explicit DeviceSession(const GlobalOptions& global, bool ray_query = false)
      : context({global.validate, global.device, global.timeout_s, ray_query, global.device_type}), pipelines(context) {}
  Context context;
  PipelineCache pipelines;
};

}  // namespace wbvh::cli
