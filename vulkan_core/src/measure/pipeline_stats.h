#pragma once
#include <nlohmann/json.hpp>
#include <span>

#include "device/context.h"
#include "device/pipeline.h"

namespace wbvh {

// Registers, local and shared memory and whatever else the driver reports
// per pipeline executable (VK_KHR_pipeline_executable_properties; pipelines
// are created with the capture flag when the device has it):
// {available: true, pipelines: {shader: [{executable, description, statistics: {name: value}}]}},
// or {available: false} when the device lacks the extension.
nlohmann::ordered_json pipeline_statistics(const Context& context, std::span<const Pipeline* const> pipelines);

}  // namespace wbvh
