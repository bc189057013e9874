// The compiled trace kernels (GLSL and Slang, as embedded) against the GPU
// interface in common/layout.h: SPIRV-Tools parses each kernel's SPIR-V, and
// every descriptor binding, specialization-constant id and the push-constant
// block must be the ones the header names, which the host code binds and
// specializes by (trace/gpu_tracer.cpp). A kernel that hard-codes a number
// the header no longer has fails here rather than in a pipeline.
#include <gtest/gtest.h>

#include <spirv-tools/libspirv.h>
#include <spirv/unified1/spirv.hpp>

#include <algorithm>
#include <cctype>
#include <cstdint>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <string_view>
#include <vector>

#include "common/layout.h"
#include "device/embedded_shaders.h"
#include "params/variants.h"

namespace wbvh {
namespace {

// What the test reads of a module: names, decorations, types, variables.
struct Reflection {
  std::map<std::uint32_t, std::string> names;                           // OpName
  std::map<std::uint32_t, std::map<std::uint32_t, std::uint32_t>> decorations;  // id -> decoration -> literal
  std::map<std::uint32_t, std::map<std::uint32_t, std::uint32_t>> member_offsets;  // struct -> member -> Offset
  std::map<std::uint32_t, std::vector<std::uint32_t>> struct_members;  // struct -> member type ids
  std::map<std::uint32_t, std::uint32_t> scalar_bytes;                 // int / float type -> size
  std::map<std::uint32_t, std::uint32_t> pointee;                      // pointer type -> pointee type
  std::map<std::uint32_t, std::uint32_t> variable_type;                // variable -> pointer type
  std::map<std::uint32_t, std::uint32_t> variable_storage;             // variable -> storage class
  std::map<std::uint32_t, std::vector<std::uint32_t>> composites;      // OpSpecConstantComposite constituents
  std::map<std::uint32_t, std::uint32_t> spec_defaults;                 // OpSpecConstant: its default (first word)

  std::optional<std::uint32_t> decoration(std::uint32_t id, spv::Decoration d) const {
    const auto i = decorations.find(id);
    if (i == decorations.end()) return std::nullopt;
    const auto j = i->second.find(static_cast<std::uint32_t>(d));
    if (j == i->second.end()) return std::nullopt;
    return j->second;
  }
  std::string name(std::uint32_t id) const {
    const auto i = names.find(id);
    return i == names.end() ? "" : i->second;
  }
  // Bytes of a type made of 32-bit scalars and structs (what TracePush is).
  std::uint32_t size_of(std::uint32_t type) const {
    if (const auto s = scalar_bytes.find(type); s != scalar_bytes.end()) return s->second;
    const auto& members = struct_members.at(type);
    std::uint32_t end = 0;
    for (std::uint32_t m = 0; m < members.size(); ++m)
      end = std::max(end, member_offsets.at(type).at(m) + size_of(members[m]));
    return end;
  }
};

std::string literal_string(const std::uint32_t* words) {
  return std::string(reinterpret_cast<const char*>(words));  // NUL-terminated, padded to words
}

spv_result_t read_instruction(void* user, const spv_parsed_instruction_t* in) {
  auto& r = *static_cast<Reflection*>(user);
  const std::uint32_t* w = in->words;
  switch (static_cast<spv::Op>(in->opcode)) {
    case spv::OpName: r.names[w[1]] = literal_string(w + 2); break;
    case spv::OpDecorate:
      if (in->num_words >= 4) r.decorations[w[1]][w[2]] = w[3];
      break;
    case spv::OpMemberDecorate:
      if (w[3] == spv::DecorationOffset) r.member_offsets[w[1]][w[2]] = w[4];
      break;
    case spv::OpTypeStruct: r.struct_members[w[1]].assign(w + 2, w + in->num_words); break;
    case spv::OpTypeInt:
    case spv::OpTypeFloat: r.scalar_bytes[w[1]] = w[2] / 8; break;
    case spv::OpTypePointer: r.pointee[w[1]] = w[3]; break;
    case spv::OpVariable:
      r.variable_type[w[2]] = w[1];
      r.variable_storage[w[2]] = w[3];
      break;
    case spv::OpSpecConstantComposite: r.composites[w[2]].assign(w + 3, w + in->num_words); break;
    case spv::OpSpecConstant: r.spec_defaults[w[2]] = w[3]; break;
    default: break;
  }
  return SPV_SUCCESS;
}

Reflection reflect(const EmbeddedShader& shader) {
  Reflection r;
  spv_context context = spvContextCreate(SPV_ENV_VULKAN_1_2);
  spv_diagnostic diagnostic = nullptr;
  const spv_result_t result = spvBinaryParse(context, &r, shader.spirv.data(), shader.spirv.size(), nullptr,
                                             read_instruction, &diagnostic);
  const std::string why = diagnostic ? diagnostic->error : "";
  spvDiagnosticDestroy(diagnostic);
  spvContextDestroy(context);
  if (result != SPV_SUCCESS) ADD_FAILURE() << shader.name << ": SPIR-V does not parse: " << why;
  return r;
}

// The trace kernels' bindings by buffer name: GLSL names the block type
// (`buffer Rays { ... }`, its variable is unnamed), Slang the variable.
const std::map<std::string, std::uint32_t> kBindingByName = {
    {"rays", gpu::kBindingRays}, {"hits", gpu::kBindingHits},   {"paths", gpu::kBindingPaths},
    {"state", gpu::kBindingState}, {"image", gpu::kBindingImage},
};
// Specialization constants by name; the workgroup's are the WorkgroupSize
// composite's first two constituents (unnamed in GLSL).
const std::map<std::string, std::uint32_t> kSpecByName = {
    {"ARITY", gpu::kSpecArity},         {"STACK_SIZE", gpu::kSpecStackSize},
    {"COUNTERS", gpu::kSpecCounters},   {"FETCH_THRESHOLD", gpu::kSpecFetchThreshold},
    {"QUANTIZED", gpu::kSpecQuantized},
    {"STACK_ENTRY", gpu::kSpecStackEntry}, {"TEST_TRAVERSAL_SPIN", gpu::kSpecTestTraversalSpin},
    {"TEST_COUNT_SPECULATION", gpu::kSpecTestCountSpeculation},
};

std::string lowercase(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

// What one kernel declares, as the header's names.
struct KernelInterface {
  std::map<std::string, std::uint32_t> bindings;  // buffer name -> binding
  std::map<std::string, std::uint32_t> spec_ids;  // constant name -> SpecId
  std::map<std::string, std::uint32_t> spec_defaults;  // constant name -> default (32-bit scalars)
  std::optional<std::uint32_t> workgroup_x_id, workgroup_y_id;
  std::optional<std::uint32_t> push_constant_bytes;
};

KernelInterface interface_of(const EmbeddedShader& shader) {
  const Reflection r = reflect(shader);
  KernelInterface k;
  for (const auto& [variable, storage] : r.variable_storage) {
    const std::uint32_t pointee = r.pointee.at(r.variable_type.at(variable));
    if (storage == spv::StorageClassPushConstant) {
      EXPECT_FALSE(k.push_constant_bytes) << shader.name << ": two push-constant blocks";
      k.push_constant_bytes = r.size_of(pointee);
    }
    const auto binding = r.decoration(variable, spv::DecorationBinding);
    if (!binding) continue;
    EXPECT_EQ(r.decoration(variable, spv::DecorationDescriptorSet).value_or(~0u), 0u)
        << shader.name << ": binding " << *binding << " is not in set 0";
    const std::string name = lowercase(r.name(variable).empty() ? r.name(pointee) : r.name(variable));
    EXPECT_TRUE(k.bindings.emplace(name, *binding).second) << shader.name << ": two buffers named " << name;
  }
  for (const auto& [id, decorations] : r.decorations) {
    if (const auto builtin = r.decoration(id, spv::DecorationBuiltIn);
        builtin && *builtin == spv::BuiltInWorkgroupSize && r.composites.count(id)) {
      const auto& parts = r.composites.at(id);
      k.workgroup_x_id = r.decoration(parts.at(0), spv::DecorationSpecId);
      k.workgroup_y_id = r.decoration(parts.at(1), spv::DecorationSpecId);
    }
    const auto spec_id = r.decoration(id, spv::DecorationSpecId);
    if (spec_id && !r.name(id).empty()) k.spec_ids[r.name(id)] = *spec_id;
    if (spec_id && !r.name(id).empty() && r.spec_defaults.count(id)) k.spec_defaults[r.name(id)] = r.spec_defaults.at(id);
  }
  return k;
}

std::vector<EmbeddedShader> trace_kernels() {
  std::vector<EmbeddedShader> out;
  for (const auto& s : embedded_shaders())
    if (s.name.starts_with("trace/")) out.push_back(s);
  return out;
}

bool traverses(std::string_view name) {
  return name.find("traverse") != std::string_view::npos || name.find("single") != std::string_view::npos;
}

// The stage kernels; every variant's traversal kernels are the registry's
// (Variants.EveryDeclaredKernelIsEmbeddedAndNoOther).
TEST(InterfaceReflection, TheStageKernelsAreEmbedded) {
  std::set<std::string> names;
  for (const auto& s : trace_kernels()) names.emplace(s.name);
  for (const char* kernel : {"trace/generate", "trace/shade"}) EXPECT_TRUE(names.count(kernel)) << kernel;
  EXPECT_GT(names.size(), 16u);
}

TEST(InterfaceReflection, BindingsAreTheHeaders) {
  for (const auto& shader : trace_kernels()) {
    const KernelInterface k = interface_of(shader);
    for (const auto& [name, binding] : k.bindings) {
      const auto expected = kBindingByName.find(name);
      if (expected == kBindingByName.end()) {
        ADD_FAILURE() << shader.name << ": buffer '" << name << "' at binding " << binding << " is not in layout.h";
        continue;
      }
      EXPECT_EQ(binding, expected->second) << shader.name << ": buffer " << name;
      EXPECT_LT(binding, gpu::kTraceBufferCount) << shader.name << ": buffer " << name;
    }
    // Every kernel writes rays or hits and counts in the state buffer.
    EXPECT_TRUE(k.bindings.count("state")) << shader.name;
    if (traverses(shader.name)) {
      EXPECT_TRUE(k.bindings.count("rays")) << shader.name;
      EXPECT_TRUE(k.bindings.count("hits")) << shader.name;
    }
  }
}

TEST(InterfaceReflection, SpecializationIdsAreTheHeaders) {
  for (const auto& shader : trace_kernels()) {
    const KernelInterface k = interface_of(shader);
    EXPECT_EQ(k.workgroup_x_id, gpu::kSpecWorkgroupX) << shader.name << ": workgroup x";
    EXPECT_EQ(k.workgroup_y_id, gpu::kSpecWorkgroupY) << shader.name << ": workgroup y";
    for (const auto& [name, id] : k.spec_ids) {
      if (name == "WORKGROUP_X" || name == "WORKGROUP_Y") continue;  // Slang names them; checked above
      const auto expected = kSpecByName.find(name);
      if (expected == kSpecByName.end()) {
        ADD_FAILURE() << shader.name << ": specialization constant " << name << " (id " << id << ") is not in layout.h";
        continue;
      }
      EXPECT_EQ(id, expected->second) << shader.name << ": " << name;
      EXPECT_LT(id, gpu::kTraceSpecCount) << shader.name << ": " << name;
    }
    // The traversal kernels take every id the host specializes.
    if (traverses(shader.name))
      for (const auto& [name, id] : kSpecByName) EXPECT_TRUE(k.spec_ids.count(name)) << shader.name << ": " << name;
  }
}

// The kernels' own default stack size is the registry's for their variant and
// language (one source: src/params/variants.json), though the host specializes it.
TEST(InterfaceReflection, StackSizeDefaultsAreTheRegistrys) {
  std::size_t checked = 0;
  for (const Variant& v : variants()) {
    if (!v.kernel || !v.stack) continue;
    for (const auto& [language, file] : v.kernels)
      for (const std::string stage : {"traverse", "single"}) {
        const std::string name = v.kernel_name(language, stage, false);
        for (const auto& shader : trace_kernels()) {
          if (shader.name != name) continue;
          const KernelInterface k = interface_of(shader);
          ASSERT_TRUE(k.spec_defaults.count("STACK_SIZE")) << name;
          EXPECT_EQ(k.spec_defaults.at("STACK_SIZE"), v.stack->default_entries.at(language)) << name;
          ++checked;
        }
      }
  }
  EXPECT_EQ(checked, 2u * 4u);  // sorting_network in two languages, cwbvh, shared_stack
}

TEST(InterfaceReflection, PushConstantsAreTracePush) {
  for (const auto& shader : trace_kernels()) {
    const KernelInterface k = interface_of(shader);
    ASSERT_TRUE(k.push_constant_bytes) << shader.name << ": no push constants";
    EXPECT_EQ(*k.push_constant_bytes, sizeof(gpu::TracePush)) << shader.name;
  }
}

}  // namespace
}  // namespace wbvh
