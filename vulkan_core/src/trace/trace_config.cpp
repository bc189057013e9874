#include "trace/trace_config.h"

#include <algorithm>
#include <charconv>

#include "common/error.h"
#include "common/layout.h"
#include "params/parameters.h"

namespace wbvh {

std::string to_string(KernelMode mode) { return mode == KernelMode::kSingle ? "single" : "separated"; }

KernelMode kernel_mode_from_string(const std::string& name) {
  if (name == "separated") return KernelMode::kSeparated;
  if (name == "single") return KernelMode::kSingle;
  throw Error("unknown kernel mode " + name);
}

std::string to_string(NodeFormat format) { return format == NodeFormat::kQuantized ? "quantized" : "full"; }

NodeFormat node_format_from_string(const std::string& name) {
  if (name == "full") return NodeFormat::kFull;
  if (name == "quantized") return NodeFormat::kQuantized;
  throw Error("unknown node format " + name);
}

std::string to_string(StackEntry entry) { return entry == StackEntry::kNodeDistance ? "node_distance" : "node"; }

StackEntry stack_entry_from_string(const std::string& name) {
  if (name == "node") return StackEntry::kNode;
  if (name == "node_distance") return StackEntry::kNodeDistance;
  throw Error("unknown stack entry " + name);
}

std::string to_string(Traversal traversal) { return traversal == Traversal::kCwbvh ? "cwbvh" : "sorting_network"; }

Traversal traversal_from_string(const std::string& name) {
  if (name == "sorting_network") return Traversal::kSortingNetwork;
  if (name == "cwbvh") return Traversal::kCwbvh;
  throw Error("unknown traversal " + name);
}

std::uint32_t effective_stack_size(const TraceConfig& config) {
  if (config.stack_size != 0) return config.stack_size;
  // CWBVH entries are node or triangle groups of 8 bytes, at most about one
  // per tree level: 32 of them are the sorting network's 256 bytes per ray.
  if (config.traversal == Traversal::kCwbvh) return 32;
  return config.language == "slang" ? 96 : 64;  // the paper's (Table 1's caption)
}

Extent2 parse_extent(const std::string& text, const std::string& flag) {
  Extent2 e;
  const auto x = text.find('x');
  const char* end = text.data() + text.size();
  const auto [p1, e1] = std::from_chars(text.data(), text.data() + (x == std::string::npos ? 0 : x), e.x);
  const auto [p2, e2] = x == std::string::npos ? std::from_chars_result{nullptr, std::errc::invalid_argument}
                                               : std::from_chars(text.data() + x + 1, end, e.y);
  if (x == std::string::npos || e1 != std::errc{} || e2 != std::errc{} || p1 != text.data() + x || p2 != end ||
      e.x == 0 || e.y == 0)
    throw Error(flag + " " + text + ": expected WxH with positive integers, e.g. 32x2");
  return e;
}

void validate(const TraceConfig& config) {
  RunParameters values;
  values.trace = config;
  if (config.traversal == Traversal::kCwbvh) values.build.arity = gpu::kCwbvhArity;  // the build's to check
  check_parameters(values);
}

void check_workgroup_supported(const Context& context, Extent2 wg) {
  const auto& limits = context.properties().limits;
  const std::string size = std::to_string(wg.x) + "x" + std::to_string(wg.y);
  if (wg.x > limits.maxComputeWorkGroupSize[0] || wg.y > limits.maxComputeWorkGroupSize[1])
    throw Error("--workgroup " + size + ": exceeds maxComputeWorkGroupSize " +
                    std::to_string(limits.maxComputeWorkGroupSize[0]) + "x" +
                    std::to_string(limits.maxComputeWorkGroupSize[1]) + " of " + context.properties().deviceName,
                ExitCode::kUnsupported);
  if (wg.area() > limits.maxComputeWorkGroupInvocations)
    throw Error("--workgroup " + size + ": " + std::to_string(wg.area()) +
                    " invocations exceed maxComputeWorkGroupInvocations " +
                    std::to_string(limits.maxComputeWorkGroupInvocations) + " of " + context.properties().deviceName,
                ExitCode::kUnsupported);
}

std::uint32_t effective_fetch_threshold(const TraceConfig& config, std::uint32_t subgroup_size) {
  if (config.fetch_threshold != 0) {
    if (config.fetch_threshold > subgroup_size)
      throw Error("--fetch-threshold " + std::to_string(config.fetch_threshold) + ": at most the subgroup size " +
                  std::to_string(subgroup_size));
    return config.fetch_threshold;
  }
  return std::max(1u, (20u * subgroup_size + 16u) / 32u);
}

}  // namespace wbvh
