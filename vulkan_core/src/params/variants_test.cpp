#include "params/variants.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <set>

#include "common/error.h"
#include "device/embedded_shaders.h"
#include "params/parameters.h"
#include "trace/trace_bvh.h"

namespace wbvh {
namespace {

bool embedded(const std::string& name) {
  const auto shaders = embedded_shaders();
  return std::any_of(shaders.begin(), shaders.end(), [&](const EmbeddedShader& s) { return s.name == name; });
}

// The kernel build and the core read one declaration: every kernel a variant
// names is embedded, in its languages only.
TEST(Variants, EveryDeclaredKernelIsEmbeddedAndNoOther) {
  std::set<std::string> named;
  for (const Variant& v : variants()) {
    if (!v.kernel) continue;
    for (const std::string language : {"glsl", "slang"})
      for (const std::string stage : {"traverse", "single"})
        for (const bool clock : {false, true}) {
          SCOPED_TRACE(v.name + " " + language + " " + stage);
          if (v.kernels.contains(language)) {
            const std::string name = v.kernel_name(language, stage, clock);
            EXPECT_TRUE(embedded(name)) << name;
            named.insert(name);
          } else {
            try {
              v.kernel_name(language, stage, clock);
              ADD_FAILURE() << "a kernel name for a language without kernels";
            } catch (const Error& e) {
              EXPECT_EQ(e.code(), ExitCode::kUnsupported);
            }
          }
        }
  }
  // Every traversal kernel embedded belongs to a variant (no stale stub).
  for (const EmbeddedShader& s : embedded_shaders()) {
    const std::string name(s.name);
    const bool trace_kernel = name.find("traverse") != std::string::npos || name.find("single") != std::string::npos;
    if (name.starts_with("trace/") && trace_kernel) EXPECT_TRUE(named.contains(name)) << name;
  }
  EXPECT_GE(named.size(), 4u * 4u);  // sorting_network (two languages), cwbvh, shared_stack, ray_query
}

TEST(Variants, TheParameterTableTakesItsChoicesAndRulesFromTheRegistry) {
  for (const char* parameter : {"traversal", "backend"}) {
    EXPECT_EQ(find_parameter(parameter).choices, variant_names(parameter)) << parameter;
    EXPECT_GE(variant_names(parameter).size(), 3u);
  }
  for (const Variant& v : variants()) {
    SCOPED_TRACE(v.name);
    if (v.encoder) EXPECT_TRUE(has_encoder(*v.encoder)) << *v.encoder;
    for (const auto& [name, rule] : v.required) {
      const Parameter& p = find_parameter(name);  // throws for a name the table does not have
      ASSERT_FALSE(rule.values.empty());
      for (const nlohmann::json& value : rule.values) EXPECT_NO_THROW(parse_parameter(p, parameter_text(p, value)));
    }
    if (v.parameter == "traversal") {
      ASSERT_TRUE(v.stack.has_value());
      EXPECT_TRUE(v.stack->memory == "local" || v.stack->memory == "shared");
      for (const auto& [language, file] : v.kernels) EXPECT_TRUE(v.stack->default_entries.contains(language));
      // An entry size for every stack_entry value the variant allows.
      const Parameter& entry = find_parameter("stack_entry");
      for (const nlohmann::json& value : entry.choices) {
        const auto rule = v.required.find("stack_entry");
        const bool allowed = rule == v.required.end() ||
                             std::find(rule->second.values.begin(), rule->second.values.end(), value) !=
                                 rule->second.values.end();
        EXPECT_EQ(v.stack->entry_bytes.contains(value.get<std::string>()), allowed) << value;
      }
    }
  }
  const nlohmann::ordered_json table = parameter_table_json();
  ASSERT_EQ(table["variants"].size(), variants().size());
  EXPECT_EQ(table["variants"][1]["name"], "cwbvh");
  EXPECT_EQ(table["variants"][1]["requires"]["arity"]["values"], nlohmann::ordered_json({8}));
}

// The stack a run reports comes from the registry: the CWBVH's 32 entries of
// 8 bytes, the sorting network's 64 (GLSL) or 96 (Slang) of 4 or 8.
TEST(Variants, StackSizesComeFromTheRegistry) {
  TraceConfig c;
  EXPECT_EQ(effective_stack_size(c), 64u);
  EXPECT_EQ(stack_entry_bytes(c), 4u);
  c.language = "slang";
  EXPECT_EQ(effective_stack_size(c), 96u);
  c.stack_entry = StackEntry::kNodeDistance;
  EXPECT_EQ(stack_entry_bytes(c), 8u);
  c = {};
  c.traversal = "cwbvh";
  EXPECT_EQ(effective_stack_size(c), 32u);
  EXPECT_EQ(stack_entry_bytes(c), 8u);
  c.stack_size = 40;
  EXPECT_EQ(effective_stack_size(c), 40u);
  c = {};
  c.traversal = "shared_stack";
  c.language = "slang";
  try {
    effective_stack_size(c);
    ADD_FAILURE() << "a Slang stack for a GLSL-only variant";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ExitCode::kUnsupported);
  }
}

// A backend's language rule is its kernels': the driver's ray queries are GLSL only.
TEST(Variants, BackendsWithoutAKernelInTheLanguageAreUnsupported) {
  RunParameters v;
  v.backend = "ray_query";
  v.trace.language = "slang";
  try {
    check_parameters(v);
    ADD_FAILURE() << "ray_query accepted slang";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ExitCode::kUnsupported);
    EXPECT_NE(std::string(e.what()).find("--backend ray_query with --language slang"), std::string::npos) << e.what();
  }
  v.backend = "embree";  // the host's: no kernels, any language value
  EXPECT_NO_THROW(check_parameters(v));
  v.backend = "gpu";
  v.trace.traversal = "cwbvh";
  v.trace.language = "glsl";
  v.build.arity = 4;
  EXPECT_THROW(check_parameters(v), Error);  // the traversal variant's rules apply through gpu
  v.backend = "ray_query";
  EXPECT_NO_THROW(check_parameters(v));  // the driver traverses: the traversal does not apply
}

}  // namespace
}  // namespace wbvh
