#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "common/error.h"

#include "device/context.h"
#include "params/enum_names.h"
#include "params/variants.h"

namespace wbvh {

// separated: one dispatch per stage per bounce (generate, traverse, shade);
// single: one persistent dispatch runs every stage of a view.
enum class KernelMode { kSeparated, kSingle };
inline constexpr EnumName<KernelMode> kKernelModeNames[] = {{KernelMode::kSeparated, "separated"},
                                                            {KernelMode::kSingle, "single"}};
std::string to_string(KernelMode mode);
KernelMode kernel_mode_from_string(const std::string& name);  // throws wbvh::Error

// How the traversal reads the BVH: full (the build's layout, float child
// boxes) or quantized (8-bit child boxes, nodes/quantize.h).
enum class NodeFormat { kFull, kQuantized };
inline constexpr EnumName<NodeFormat> kNodeFormatNames[] = {{NodeFormat::kFull, "full"},
                                                            {NodeFormat::kQuantized, "quantized"}};
std::string to_string(NodeFormat format);
NodeFormat node_format_from_string(const std::string& name);  // throws wbvh::Error

// What a traversal stack entry holds: the node reference (the paper's 4
// bytes), or the reference and its box's entry distance (8 bytes, culled at pop).
enum class StackEntry { kNode, kNodeDistance };
inline constexpr EnumName<StackEntry> kStackEntryNames[] = {{StackEntry::kNode, "node"},
                                                            {StackEntry::kNodeDistance, "node_distance"}};
std::string to_string(StackEntry entry);
StackEntry stack_entry_from_string(const std::string& name);  // throws wbvh::Error

struct Extent2 {
  std::uint32_t x = 0, y = 0;
  std::uint64_t area() const { return std::uint64_t{x} * y; }
};
// "32x2" -> {32, 2}; `flag` names the option in errors.
Extent2 parse_extent(const std::string& text, const std::string& flag);

// Everything about how a view is rendered that is not the scene or the BVH.
struct TraceConfig {
  KernelMode kernel = KernelMode::kSeparated;
  Extent2 workgroup{32, 2};
  Extent2 resolution{256, 256};
  std::uint32_t stack_size = 0;               // entries per ray; 0: the paper's 64 (GLSL) or 96 (Slang)
  StackEntry stack_entry = StackEntry::kNode;  // specialization constant
  std::uint32_t spp = 15;                     // samples per pixel
  std::uint32_t bounces = 8;                  // diffuse bounces after the primary hit
  std::uint32_t repeat = 3;                   // timed renders of every view
  bool counters = false;                      // count nodes, boxes, triangles (specialization constant)
  std::uint32_t fetch_threshold = 0;          // 0: the paper's 20 of 32 lanes, scaled to the subgroup
  std::uint32_t persistent_workgroups = 0;    // single kernel: 0 = as many as discovery admits
  bool record = false;                        // keep every launch's rays and hits (wbvh verify)
  bool test_count_speculation = false;        // test hook, no flag: counters count the timed kernels' speculation
  std::string language = "glsl";              // of the trace kernels: glsl or slang
  NodeFormat nodes = NodeFormat::kFull;       // specialization constant
  std::string traversal = "sorting_network";  // a traversal variant (params/variants.json): its kernels

  std::uint32_t launches() const { return spp * (bounces + 1); }
  std::uint32_t pixels() const { return resolution.x * resolution.y; }
};

// Traversal stack entries per ray: stack_size, or the traversal variant's
// default for the language (params/variants.json).
std::uint32_t effective_stack_size(const TraceConfig& config);
// Bytes of one stack entry of the config's traversal variant.
std::uint32_t stack_entry_bytes(const TraceConfig& config);

// Checks the config, traced by `backend` over a BVH of `arity`, against the
// parameter table and the variants' rules (params/parameters.h); throws
// wbvh::Error naming the flag.
void validate(const TraceConfig& config, std::uint32_t arity, const std::string& backend);

// Refuses (ExitCode::kUnsupported) a workgroup the device cannot launch.
void check_workgroup_supported(const Context& context, Extent2 workgroup);

// The paper fetches rays when fewer than 20 of 32 lanes are busy; the same
// fraction of the device's subgroup (at least 1), unless the user chose.
std::uint32_t effective_fetch_threshold(const TraceConfig& config, std::uint32_t subgroup_size);

// Constants of the path tracer both backends share.
inline constexpr float kAlbedo = 0.7f;
// Secondary rays start this fraction of the scene's diagonal off the surface.
inline constexpr float kRayOffsetFraction = 2e-5f;

}  // namespace wbvh
