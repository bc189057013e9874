#include "params/trace_config.h"

#include <algorithm>
#include <charconv>

#include "common/error.h"
#include "common/layout.h"
#include "params/parameters.h"

namespace wbvh {

std::string to_string(KernelMode mode) { return enum_name(kKernelModeNames, mode); }
KernelMode kernel_mode_from_string(const std::string& name) {
  return enum_value(kKernelModeNames, name, "kernel mode");
}

std::string to_string(NodeFormat format) { return enum_name(kNodeFormatNames, format); }
NodeFormat node_format_from_string(const std::string& name) {
  return enum_value(kNodeFormatNames, name, "node format");
}

std::string to_string(StackEntry entry) { return enum_name(kStackEntryNames, entry); }
StackEntry stack_entry_from_string(const std::string& name) {
  return enum_value(kStackEntryNames, name, "stack entry");
}

std::uint32_t effective_stack_size(const TraceConfig& config) {
  if (config.stack_size != 0) return config.stack_size;
  const Variant& variant = find_variant("traversal", config.traversal);
  const auto entries = variant.stack->default_entries.find(config.language);
  if (entries == variant.stack->default_entries.end())
    throw Error("--traversal " + config.traversal + " with --language " + config.language + ": the " +
                    config.traversal + " kernels are " + variant.languages_text() + " only",
                ExitCode::kUnsupported);
  return entries->second;
}

std::uint32_t stack_entry_bytes(const TraceConfig& config) {
  const Variant& variant = find_variant("traversal", config.traversal);
  const auto bytes = variant.stack->entry_bytes.find(to_string(config.stack_entry));
  if (bytes == variant.stack->entry_bytes.end())
    throw Error("internal: --traversal " + config.traversal + " has no stack entry " + to_string(config.stack_entry));
  return bytes->second;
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

void validate(const TraceConfig& config, std::uint32_t arity, const std::string& backend) {
  RunParameters values;
  values.trace = config;
  values.build.arity = arity;
  values.backend = backend;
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
