#include "params/parameters.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <limits>
#include <sstream>

#include "bvh/params.h"
#include "common/error.h"
#include "common/layout.h"

namespace wbvh {
namespace {

using Value = ParameterValue;
constexpr double kFloatMax = std::numeric_limits<float>::max();
// Launch slots of one view (spp x (bounces + 1)): the trace state buffer
// holds one TraceSlot per launch.
constexpr std::uint64_t kMaxLaunches = 1u << 20;

Parameter base(std::string name, std::string flag, ParameterStage stage, ParameterType type, std::string help) {
  Parameter p;
  p.name = std::move(name);
  p.flag = std::move(flag);
  p.stage = stage;
  p.type = type;
  p.help = std::move(help);
  return p;
}

std::string extent_text(Extent2 e) { return std::to_string(e.x) + "x" + std::to_string(e.y); }

// Parameters of the common field types, reached through `field` (a generic
// lambda returning the member of a const or non-const RunParameters).
template <typename Field>
Parameter integer(std::string name, std::string flag, ParameterStage stage, std::string help, double minimum,
                  double maximum, Field field) {
  Parameter p = base(std::move(name), std::move(flag), stage, ParameterType::kInteger, std::move(help));
  p.minimum = minimum;
  p.maximum = maximum;
  p.get = [field](const RunParameters& v) { return Value(field(v)); };
  p.put = [field](RunParameters& v, const Value& value) { field(v) = value.get<std::uint32_t>(); };
  return p;
}

template <typename Field>
Parameter real(std::string name, std::string flag, std::string help, Field field) {
  Parameter p = base(std::move(name), std::move(flag), ParameterStage::kBuild, ParameterType::kReal, std::move(help));
  p.minimum = 0.0;
  p.exclusive_minimum = true;
  p.maximum = kFloatMax;  // the core computes in float
  p.get = [field](const RunParameters& v) { return Value(double{field(v)}); };
  p.put = [field](RunParameters& v, const Value& value) { field(v) = static_cast<float>(value.get<double>()); };
  return p;
}

template <typename Field>
Parameter extent(std::string name, std::string flag, ParameterStage stage, std::string help, std::uint64_t max_area,
                 Field field) {
  Parameter p = base(std::move(name), std::move(flag), stage, ParameterType::kExtent, std::move(help));
  p.max_area = max_area;
  p.get = [field](const RunParameters& v) { return Value(extent_text(field(v))); };
  p.put = [field, flag = p.flag](RunParameters& v, const Value& value) {
    field(v) = parse_extent(value.get<std::string>(), flag);
  };
  return p;
}

Parameter choice(std::string name, std::string flag, ParameterStage stage, std::string help,
                 std::vector<Value> choices) {
  Parameter p = base(std::move(name), std::move(flag), stage, ParameterType::kChoice, std::move(help));
  p.choices = std::move(choices);
  return p;
}

// A choice parameter's values: the enumeration's names (trace_config.h).
template <typename E, std::size_t N>
std::vector<Value> names(const EnumName<E> (&all)[N]) {
  const std::vector<std::string> text = enum_names(all);
  return {text.begin(), text.end()};
}

std::vector<Parameter> make_table() {
  using S = ParameterStage;
  const std::vector<std::string> build_commands{"build", "run", "verify"}, trace_commands{"run", "verify"};
  std::vector<Parameter> t;

  // --- BVH construction (bvh/README.md) ------------------------------------
  auto& builder = t.emplace_back(choice("builder", "--builder", S::kBuild, "Binary builder (ploc is PLOC++)",
                                        names(kBuilderNames)));
  builder.get = [](const RunParameters& v) { return Value(to_string(v.build.builder)); };
  builder.put = [](RunParameters& v, const Value& x) { v.build.builder = builder_from_string(x.get<std::string>()); };

  auto& arity = t.emplace_back(choice("arity", "--arity", S::kBuild, "Children per wide node", {2, 4, 6, 8}));
  arity.specialization_constants = {gpu::kSpecArity};
  arity.verify_axis = true;
  arity.get = [](const RunParameters& v) { return Value(v.build.arity); };
  arity.put = [](RunParameters& v, const Value& x) { v.build.arity = x.get<std::uint32_t>(); };

  t.push_back(real("ct", "--ct", "SAH traversal cost c_t of the leaf collapse",
                   [](auto& v) -> auto& { return v.build.ct; }));
  t.push_back(real("ci", "--ci", "SAH per-triangle intersection cost c_i",
                   [](auto& v) -> auto& { return v.build.ci; }));
  // The device's nearest-neighbour search keeps its window of boxes in registers.
  t.push_back(integer("ploc_radius", "--ploc-radius", S::kBuild, "PLOC++ neighbour search radius", 1,
                      WBVH_PLOC_MAX_RADIUS, [](auto& v) -> auto& { return v.build.ploc_radius; }));
  t.push_back(integer("max_leaf_size", "--max-leaf-size", S::kBuild,
                      "Most triangles in a leaf (the leaf reference has 4 count bits)", 1, gpu::kMaxLeafSize,
                      [](auto& v) -> auto& { return v.build.max_leaf_size; }));
  // A treelet of 2 entries has one topology: 1 and 2 would silently mean 0.
  static_assert(WBVH_TREELET_MAX_LEAVES == 7);
  auto& treelet = t.emplace_back(choice("treelet_leaves", "--treelet-leaves", S::kBuild,
                                        "PLOC++: entries per restructured treelet (0: none, as the paper)",
                                        {0, 3, 4, 5, 6, 7}));
  treelet.get = [](const RunParameters& v) { return Value(v.build.treelet_leaves); };
  treelet.put = [](RunParameters& v, const Value& x) { v.build.treelet_leaves = x.get<std::uint32_t>(); };
  t.push_back(integer("treelet_min_triangles", "--treelet-min-triangles", S::kBuild,
                      "PLOC++: restructure only the treelets whose root has at least this many triangles below it", 1,
                      gpu::kLeafFirstMask + 1.0, [](auto& v) -> auto& { return v.build.treelet_min_triangles; }));
  for (Parameter& p : t) p.commands = build_commands, p.json_key = "build." + p.name;

  // --- Traversal -------------------------------------------------------------
  const std::size_t first_trace = t.size();
  auto& kernel = t.emplace_back(choice("kernel", "--kernel", S::kTrace,
                                       "Kernel mode: a dispatch per stage (separated) or one persistent dispatch (single)",
                                       names(kKernelModeNames)));
  kernel.verify_axis = true;
  kernel.get = [](const RunParameters& v) { return Value(to_string(v.trace.kernel)); };
  kernel.put = [](RunParameters& v, const Value& x) { v.trace.kernel = kernel_mode_from_string(x.get<std::string>()); };

  // The device's limits decide the largest workgroup (exit 3 beyond them).
  auto& workgroup = t.emplace_back(extent("workgroup", "--workgroup", S::kTrace,
                                          "Workgroup size XxY of the trace kernels", 0,
                                          [](auto& v) -> auto& { return v.trace.workgroup; }));
  workgroup.specialization_constants = {gpu::kSpecWorkgroupX, gpu::kSpecWorkgroupY};
  workgroup.verify_axis = true;

  auto& language = t.emplace_back(choice("language", "--language", S::kTrace, "Traversal kernel language",
                                         {"glsl", "slang"}));
  language.get = [](const RunParameters& v) { return Value(v.trace.language); };
  language.put = [](RunParameters& v, const Value& x) { v.trace.language = x.get<std::string>(); };

  auto& nodes = t.emplace_back(choice("nodes", "--nodes", S::kTrace,
                                      "Child boxes the traversal reads: float (full) or 8-bit (quantized)",
                                      names(kNodeFormatNames)));
  nodes.specialization_constants = {gpu::kSpecQuantized};
  nodes.verify_axis = true;
  nodes.json_key = "trace.nodes.format";
  nodes.get = [](const RunParameters& v) { return Value(to_string(v.trace.nodes)); };
  nodes.put = [](RunParameters& v, const Value& x) { v.trace.nodes = node_format_from_string(x.get<std::string>()); };

  // Selects the kernels (params/variants.json), not a specialization constant.
  std::string traversal_help = "How the traversal walks the BVH:";
  for (const Variant& v : variants())
    if (v.parameter == "traversal")
      traversal_help += " " + v.name + " (" + v.help + "; " + v.languages_text() + ")" + ";";
  traversal_help.back() = '.';
  auto& traversal = t.emplace_back(
      choice("traversal", "--traversal", S::kTrace, traversal_help, variant_names("traversal")));
  traversal.verify_axis = true;
  traversal.get = [](const RunParameters& v) { return Value(v.trace.traversal); };
  traversal.put = [](RunParameters& v, const Value& x) { v.trace.traversal = x.get<std::string>(); };

  auto& stack = t.emplace_back(integer("stack_size", "--stack-size", S::kTrace,
                                       "Traversal stack entries per ray, overflow is an error (0: the traversal "
                                       "variant's default, the paper's 64 in GLSL and 96 in Slang for sorting_network)",
                                       0, 1024, [](auto& v) -> auto& { return v.trace.stack_size; }));
  stack.specialization_constants = {gpu::kSpecStackSize};
  stack.json_key = "trace.stack_size_requested";  // trace.stack_size: the one used

  auto& entry = t.emplace_back(choice("stack_entry", "--stack-entry", S::kTrace,
                                      "What a stack entry holds: the node reference (4 bytes, the paper's) or the "
                                      "reference and its entry distance (8 bytes, culled at pop)",
                                      names(kStackEntryNames)));
  entry.specialization_constants = {gpu::kSpecStackEntry};
  entry.verify_axis = true;
  entry.get = [](const RunParameters& v) { return Value(to_string(v.trace.stack_entry)); };
  entry.put = [](RunParameters& v, const Value& x) { v.trace.stack_entry = stack_entry_from_string(x.get<std::string>()); };

  auto& fetch = t.emplace_back(integer(
      "fetch_threshold", "--fetch-threshold", S::kTrace,
      "Fetch rays when fewer lanes of a subgroup are busy (0: 20 of 32, scaled to the subgroup size; at most the "
      "subgroup size)",
      0, 128, [](auto& v) -> auto& { return v.trace.fetch_threshold; }));
  fetch.specialization_constants = {gpu::kSpecFetchThreshold};
  fetch.json_key = "trace.fetch_threshold_requested";  // trace.fetch_threshold: the one used

  auto& persistent = t.emplace_back(integer(
      "persistent_workgroups", "--persistent-workgroups", S::kTrace,
      "Workgroups of the persistent traversal dispatch (0: what the device holds resident; single kernel: as "
      "many as occupancy discovery finds co-resident, and a run that discovers fewer than requested fails)",
      0, std::numeric_limits<std::uint32_t>::max(),
      [](auto& v) -> auto& { return v.trace.persistent_workgroups; }));
  persistent.json_key = "trace.persistent_workgroups_requested";

  for (std::size_t i = first_trace; i < t.size(); ++i) {
    t[i].commands = trace_commands;
    t[i].gpu_only = true;
    if (t[i].json_key.empty()) t[i].json_key = "trace." + t[i].name;
  }
  // The driver's traversal runs in our path tracer: its kernel mode and
  // workgroup apply, in GLSL (the only ray query kernels).
  for (Parameter& p : t)
    p.ray_query = p.name == "kernel" || p.name == "workgroup" || p.name == "language" ||
                  p.name == "persistent_workgroups";

  std::string backend_help = "Who traces:";
  for (const Variant& v : variants())
    if (v.parameter == "backend") backend_help += " " + v.name + " (" + v.help + ");";
  backend_help.back() = '.';
  auto& backend = t.emplace_back(choice("backend", "--backend", S::kTrace, backend_help, variant_names("backend")));
  backend.commands = {"run", "verify"};
  backend.json_key = "trace.backend";
  backend.get = [](const RunParameters& v) { return Value(v.backend); };
  backend.put = [](RunParameters& v, const Value& x) { v.backend = x.get<std::string>(); };

  // --- Rendering -------------------------------------------------------------
  const std::size_t first_render = t.size();
  t.push_back(extent("resolution", "--resolution", S::kRender, "Image size WxH", std::uint64_t{1} << 26,
                     [](auto& v) -> auto& { return v.trace.resolution; }));
  t.push_back(integer("spp", "--spp", S::kRender, "Samples per pixel", 1, kMaxLaunches,
                      [](auto& v) -> auto& { return v.trace.spp; }));
  t.push_back(integer("bounces", "--bounces", S::kRender, "Diffuse bounces after the primary hit", 0, 64,
                      [](auto& v) -> auto& { return v.trace.bounces; }));
  for (std::size_t i = first_render; i < t.size(); ++i)
    t[i].commands = trace_commands, t[i].json_key = "trace." + t[i].name;
  auto& repeat = t.emplace_back(integer("repeat", "--repeat", S::kRender,
                                        "Timed renders of every view (after one warm-up render)", 1, 1u << 16,
                                        [](auto& v) -> auto& { return v.trace.repeat; }));
  repeat.commands = {"run"};
  repeat.json_key = "trace.repeat";
  auto& build_repeat = t.emplace_back(integer("build_repeat", "--build-repeat", S::kRender,
                                              "Timed warm builds after the cold one (median reported)", 1, 1000,
                                              [](auto& v) -> auto& { return v.build_repeat; }));
  build_repeat.commands = {"run"};  // build.repetitions shows the count used
  // docs/measurement.md: why 200 ms on CPU drivers and 20 ms on GPUs.
  auto& min_sample = t.emplace_back(integer(
      "min_sample_ms", "--min-sample-ms", S::kRender,
      "A timed sample renders a view until it lasts this long (0: 200 ms on CPU drivers, 20 ms on GPUs)", 0, 600000,
      [](auto& v) -> auto& { return v.min_sample_ms; }));
  min_sample.commands = {"run"};
  min_sample.json_key = "trace.min_sample_ms_requested";  // trace.min_sample_ms: the one used
  auto& counters = t.emplace_back(base("counters", "--counters", S::kRender, ParameterType::kFlag,
                                       "Count nodes visited, boxes and triangles tested (exact)"));
  counters.specialization_constants = {gpu::kSpecCounters};
  counters.commands = {"run"};
  counters.gpu_only = true;  // trace.counters holds the counts
  counters.get = [](const RunParameters& v) { return Value(v.trace.counters); };
  counters.put = [](RunParameters& v, const Value& x) { v.trace.counters = x.get<bool>(); };
  return t;
}

std::string number_text(double value, bool integral) {
  if (integral && std::isfinite(value)) return std::to_string(static_cast<long long>(value));
  std::ostringstream out;
  out << value;
  return out.str();
}

}  // namespace

std::string choices_text(const Parameter& p) {
  std::string text;
  for (std::size_t i = 0; i < p.choices.size(); ++i) {
    if (i > 0) text += i + 1 == p.choices.size() ? " or " : ", ";
    text += p.choices[i].is_string() ? p.choices[i].get<std::string>() : p.choices[i].dump();
  }
  return text;
}

namespace {

[[noreturn]] void reject(const Parameter& p, const std::string& text, const std::string& rule) {
  throw Error(p.flag + " " + text + ": " + rule);
}

// A number's allowed range in words, as the errors say it.
std::string range_rule(const Parameter& p) {
  const bool integral = p.type == ParameterType::kInteger;
  if (p.type == ParameterType::kReal && p.exclusive_minimum && p.maximum == kFloatMax)
    return "must be a finite number > " + number_text(*p.minimum, false);
  if (p.maximum && *p.maximum < 1e15)
    return "must be between " + number_text(*p.minimum, integral) + " and " + number_text(*p.maximum, integral);
  return "must be at least " + number_text(*p.minimum, integral);
}

// `text`: the value as the user wrote it, for the message.
void check_value(const Parameter& p, const Value& value, const std::string& text) {
  switch (p.type) {
    case ParameterType::kChoice:
      for (const Value& c : p.choices)
        if (c == value) return;
      reject(p, text, "must be " + choices_text(p));
    case ParameterType::kInteger:
    case ParameterType::kReal: {
      const double x = value.get<double>();
      const bool below = p.exclusive_minimum ? !(x > *p.minimum) : !(x >= *p.minimum);
      const bool above = !(x <= *p.maximum);  // NaN is neither below nor within
      if (below || above) reject(p, text, range_rule(p));
      return;
    }
    case ParameterType::kExtent: {
      const Extent2 e = parse_extent(value.get<std::string>(), p.flag);
      if (p.max_area != 0 && e.area() > p.max_area)
        reject(p, text, "at most " + std::to_string(p.max_area) + " cells (x times y), not " +
                            std::to_string(e.area()));
      return;
    }
    case ParameterType::kFlag:
      return;
  }
}

// Where json_key points in `doc`, created on the way.
nlohmann::ordered_json& at_path(nlohmann::ordered_json& doc, const std::string& path) {
  nlohmann::ordered_json* node = &doc;
  std::size_t start = 0;
  while (true) {
    const std::size_t dot = path.find('.', start);
    node = &(*node)[path.substr(start, dot - start)];
    if (dot == std::string::npos) return *node;
    start = dot + 1;
  }
}

}  // namespace

const RunParameters& default_parameters() {
  static const RunParameters defaults;
  return defaults;
}

const std::vector<Parameter>& parameter_table() {
  static const std::vector<Parameter> table = make_table();
  return table;
}

const Parameter& find_parameter(std::string_view name) {
  for (const Parameter& p : parameter_table())
    if (p.name == name) return p;
  throw Error("unknown parameter " + std::string(name));
}

std::string to_string(ParameterStage stage) {
  switch (stage) {
    case ParameterStage::kBuild:
      return "build";
    case ParameterStage::kTrace:
      return "trace";
    case ParameterStage::kRender:
      return "render";
  }
  return "";
}

std::string parameter_text(const Parameter& p, const Value& value) {
  if (value.is_string()) return value.get<std::string>();
  if (p.type == ParameterType::kReal && std::abs(value.get<double>()) <= kFloatMax) {
    // The shortest text that reads back as the same float.
    char buffer[32];
    const auto [end, error] = std::to_chars(buffer, buffer + sizeof buffer, static_cast<float>(value.get<double>()));
    return error == std::errc{} ? std::string(buffer, end) : value.dump();
  }
  return value.dump();
}

ParameterValue parse_parameter(const Parameter& p, const std::string& text) {
  Value value;
  switch (p.type) {
    case ParameterType::kChoice:
      for (const Value& c : p.choices)
        if (parameter_text(p, c) == text) value = c;
      if (value.is_null()) reject(p, text, "must be " + choices_text(p));
      break;
    case ParameterType::kInteger: {
      std::uint64_t x = 0;
      const auto [end, error] = std::from_chars(text.data(), text.data() + text.size(), x);
      if (error != std::errc{} || end != text.data() + text.size() || text.empty())
        reject(p, text, "not a whole number; " + range_rule(p));
      if (x > std::uint64_t{std::numeric_limits<std::uint32_t>::max()}) reject(p, text, range_rule(p));
      value = x;
      break;
    }
    case ParameterType::kReal: {
      double x = 0;
      const auto [end, error] = std::from_chars(text.data(), text.data() + text.size(), x);
      if (error != std::errc{} || end != text.data() + text.size() || text.empty())
        reject(p, text, "not a number; " + range_rule(p));
      value = x;
      break;
    }
    case ParameterType::kExtent:
      value = extent_text(parse_extent(text, p.flag));
      break;
    case ParameterType::kFlag:
      if (text != "true" && text != "false") reject(p, text, "must be true or false");
      value = text == "true";
      break;
  }
  check_value(p, value, text);
  return value;
}

void check_parameters(const RunParameters& values) {
  for (const Parameter& p : parameter_table()) check_value(p, p.get(values), parameter_text(p, p.get(values)));
  const TraceConfig& t = values.trace;
  if (std::uint64_t{t.spp} * (t.bounces + 1) > kMaxLaunches)
    throw Error("--spp " + std::to_string(t.spp) + " with --bounces " + std::to_string(t.bounces) + ": spp x (bounces + 1) = " +
                std::to_string(std::uint64_t{t.spp} * (t.bounces + 1)) + " launches, at most " +
                std::to_string(kMaxLaunches));
  const Variant& backend = find_variant("backend", values.backend);
  check_variant(backend, values);
  if (backend.traced_by) check_variant(tracing_variant(values), values);
}

const Variant& tracing_variant(const RunParameters& values) {
  const Variant& backend = find_variant("backend", values.backend);
  if (!backend.traced_by) return backend;
  return find_variant(*backend.traced_by, find_parameter(*backend.traced_by).get(values).get<std::string>());
}

void check_variant(const Variant& variant, const RunParameters& values) {
  const std::string with = "--" + variant.parameter + " " + variant.name + " with ";
  for (const auto& [name, rule] : variant.required) {
    const Parameter& p = find_parameter(name);
    const Value value = p.get(values);
    if (std::find(rule.values.begin(), rule.values.end(), value) != rule.values.end()) continue;
    std::string allowed;
    for (const Value& a : rule.values) allowed += (allowed.empty() ? "" : " or ") + parameter_text(p, a);
    throw Error(with + p.flag + " " + parameter_text(p, value) + ": " + rule.why + " (use " + p.flag + " " + allowed +
                ")");
  }
  if (variant.kernel) variant.kernel_name(values.trace.language, "traverse", false);  // refuses a language without
}

nlohmann::ordered_json parameter_table_json() {
  const RunParameters& defaults = default_parameters();
  nlohmann::ordered_json list = nlohmann::ordered_json::array();
  for (const Parameter& p : parameter_table()) {
    static const char* const kTypes[] = {"choice", "integer", "real", "extent", "flag"};
    nlohmann::ordered_json j{{"name", p.name}, {"flag", p.flag}, {"stage", to_string(p.stage)},
                             {"type", kTypes[static_cast<int>(p.type)]}};
    if (!p.choices.empty()) j["choices"] = p.choices;
    auto number = [&](double x) {
      return p.type == ParameterType::kInteger ? nlohmann::ordered_json(static_cast<std::int64_t>(x))
                                               : nlohmann::ordered_json(x);
    };
    if (p.minimum) j[p.exclusive_minimum ? "exclusive_minimum" : "minimum"] = number(*p.minimum);
    if (p.maximum) j["maximum"] = number(*p.maximum);
    if (p.max_area) j["max_area"] = p.max_area;
    j["default"] = p.get(defaults);
    j["specialization_constants"] = p.specialization_constants;
    j["json_key"] = p.json_key.empty() ? nlohmann::ordered_json() : nlohmann::ordered_json(p.json_key);
    j["commands"] = p.commands;
    j["verify_axis"] = p.verify_axis;
    j["gpu_only"] = p.gpu_only;
    j["ray_query"] = p.ray_query;
    j["help"] = p.help;
    list.push_back(j);
  }
  return {{"parameters", list},
          {"variants", variants_json()},
          {"constraints",
           {{{"name", "launches"},
             {"rule", "spp * (bounces + 1) <= " + std::to_string(kMaxLaunches)},
             {"message", "one view's launches (samples x (bounces + 1)) each take a slot of the trace state"}}}}};
}

ParameterValue parameter_json(const Parameter& p, const RunParameters& values) {
  const Value value = p.get(values);
  if (p.type != ParameterType::kExtent) return value;
  const Extent2 e = parse_extent(value.get<std::string>(), p.flag);
  return {e.x, e.y};
}

bool applies_to(const Parameter& p, const std::string& backend) {
  if (backend == "gpu") return true;
  if (p.stage == ParameterStage::kBuild) return false;  // the other backends build their own structures
  return !p.gpu_only || (backend == "ray_query" && p.ray_query);
}

void write_parameters(nlohmann::ordered_json& doc, const RunParameters& values, const std::string& block,
                      const std::string& backend) {
  const std::string prefix = block + ".";
  for (const Parameter& p : parameter_table()) {
    if (!p.json_key.starts_with(prefix) || !applies_to(p, backend) || p.type == ParameterType::kFlag) continue;
    at_path(doc, p.json_key.substr(prefix.size())) = parameter_json(p, values);
  }
}

}  // namespace wbvh
