#pragma once
// The variant registry: every traversal variant (--traversal) and backend
// (--backend) once, declared in params/variants.json, which CMake reads too to
// generate the trace kernels' stubs. The parameter table takes its choices and
// rules from here, the tracer its kernels, the BVH preparation its node
// encoding, run and verify its stack; none of them branches on a name.
#include <cstdint>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace wbvh {

struct VariantRequirement {
  std::vector<nlohmann::json> values;  // the parameter's values the variant runs with
  std::string why;
};

struct VariantStack {
  std::map<std::string, std::uint32_t> entry_bytes;      // by the stack_entry parameter's value
  std::map<std::string, std::uint32_t> default_entries;  // by language
  std::string memory;                                    // local or shared (workgroup memory, by lane)
};

struct Variant {
  std::string name;
  std::string parameter;  // the parameter whose value selects it: traversal or backend
  std::string help;
  std::optional<std::string> kernel;          // kernel name pattern ("cwbvh_{stage}"); none: a host backend
  std::map<std::string, std::string> kernels;  // language -> its traversal file; a language not here has none
  bool scheduler = false;                      // driven by trace/scheduler.* (else its own trace_launch)
  std::optional<std::string> traced_by;        // a backend whose kernels are this parameter's variant's (gpu: traversal)
  std::map<std::string, VariantRequirement> required;  // parameter name -> what it must be
  std::optional<std::string> encoder;  // node encoding read in place of the build's nodes (trace_bvh.h)
  std::optional<VariantStack> stack;   // a stack of ours (the driver's and Embree's are not)

  // The embedded SPIR-V's name of a kernel: stage traverse or single,
  // "trace/[slang/]PATTERN[_clock]"; throws wbvh::Error where the language
  // has none (ExitCode::kUnsupported).
  std::string kernel_name(const std::string& language, const std::string& stage, bool clock) const;
  // "GLSL" or "GLSL and Slang": the languages of its kernels.
  std::string languages_text() const;
};

// Every variant in the declaration's order.
const std::vector<Variant>& variants();
// The variant `name` of `parameter`; throws wbvh::Error for unknown names.
const Variant& find_variant(std::string_view parameter, std::string_view name);
// The names of `parameter`'s variants, in order (the parameter table's choices).
std::vector<nlohmann::json> variant_names(std::string_view parameter);
// The registry as `wbvh params --json` exports it (docs/json.md).
nlohmann::ordered_json variants_json();

}  // namespace wbvh
