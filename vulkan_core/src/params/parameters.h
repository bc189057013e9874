#pragma once
// The core's parameter table: every build, traversal and render parameter
// once, with its flag, allowed values, default, specialization constant and
// JSON key. `wbvh build|run|verify` make their flags from it, the JSON
// writer prints the parameters from it, and `wbvh params --json` prints it
// for the harness, whose config schema is a checked copy of it.
#include <cstdint>
#include <functional>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "params/build_config.h"
#include "params/trace_config.h"
#include "params/variants.h"

namespace wbvh {

// Everything one `wbvh run` is parameterised by besides its scene and
// views. Defaults are the member initializers of these structs.
struct RunParameters {
  BuildConfig build;
  TraceConfig trace;
  // gpu (our Vulkan kernels), embree (Embree 3 on the host) or ray_query (the
  // driver's acceleration structures and traversal in our path tracer)
  std::string backend = "gpu";
  std::uint32_t build_repeat = 3;   // warm builds timed after the cold one (`wbvh run`)
  std::uint32_t min_sample_ms = 0;  // a timed sample lasts at least this long; 0: the device type's default
};

// The defaults (one shared instance).
const RunParameters& default_parameters();

enum class ParameterStage { kBuild, kTrace, kRender };
// choice: one of `choices`; integer / real: within [minimum, maximum]
// (exclusive_minimum: above minimum); extent: "WxH", at most max_area
// cells; flag: present or not.
enum class ParameterType { kChoice, kInteger, kReal, kExtent, kFlag };

// A value as the JSON output and `wbvh params` show it: a number, a string
// (choices and extents as text, e.g. "quantized", "32x2") or a bool.
using ParameterValue = nlohmann::json;

struct Parameter {
  std::string name;  // config key of the harness, and the last part of json_key
  std::string flag;  // "--arity"
  ParameterStage stage = ParameterStage::kBuild;
  ParameterType type = ParameterType::kFlag;
  std::string help;
  std::vector<ParameterValue> choices;
  std::optional<double> minimum, maximum;
  bool exclusive_minimum = false;
  std::uint64_t max_area = 0;  // extent: 0 = no limit of the table's own
  // Specialization constants (layout.h ids) the trace kernels receive from it.
  std::vector<std::uint32_t> specialization_constants;
  std::string json_key;               // dotted path in the JSON output; empty: not printed as such
  std::vector<std::string> commands;  // subcommands that take the flag
  bool gpu_only = false;              // meaningless for --backend embree (not printed there)
  bool ray_query = false;             // a gpu_only one that --backend ray_query takes too (printed there)
  bool verify_axis = false;           // `wbvh verify` takes a list and checks every value
  std::function<ParameterValue(const RunParameters&)> get;
  std::function<void(RunParameters&, const ParameterValue&)> put;  // of a checked value
};

const std::vector<Parameter>& parameter_table();
const Parameter& find_parameter(std::string_view name);  // throws wbvh::Error for unknown names

// A flag's text ("32x2", "2.5", "quantized") as a checked value; throws
// wbvh::Error naming the flag, the text and what is allowed.
ParameterValue parse_parameter(const Parameter& parameter, const std::string& text);
// "2, 4, 6 or 8".
std::string choices_text(const Parameter& parameter);
// A value's text form, the inverse of parse_parameter.
std::string parameter_text(const Parameter& parameter, const ParameterValue& value);
// Checks every parameter of `values` against the table and the rules that
// tie several together (spp x (bounces + 1); the backend's and the traversal
// variant's requirements, params/variants.json); throws wbvh::Error.
void check_parameters(const RunParameters& values);
// A variant's requirements on `values` and that it has kernels in their
// language (else ExitCode::kUnsupported); throws wbvh::Error naming the flags.
void check_variant(const Variant& variant, const RunParameters& values);
// The variant whose kernels trace `values`: the backend's, or for a backend
// traced by another parameter's variant (gpu: --traversal) that one's.
const Variant& tracing_variant(const RunParameters& values);

// The table as `wbvh params --json` prints it (docs/json.md).
nlohmann::ordered_json parameter_table_json();
// A parameter's value as the JSON output shows it (extents as [x, y]).
ParameterValue parameter_json(const Parameter& parameter, const RunParameters& values);
// Whether `parameter` means something for `backend` (RunParameters::backend):
// everything for gpu; for the others, what is not gpu_only (ray_query: or
// marked ray_query) and not a build parameter (they build their own).
bool applies_to(const Parameter& parameter, const std::string& backend);
// Sets every parameter whose json_key lies in `block` ("build", "trace")
// in `doc`, that block, skipping those that do not apply to `backend`.
void write_parameters(nlohmann::ordered_json& doc, const RunParameters& values, const std::string& block,
                      const std::string& backend);

std::string to_string(ParameterStage stage);

}  // namespace wbvh
