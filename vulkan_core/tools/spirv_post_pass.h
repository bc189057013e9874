// SPIR-V post-pass of tools/slang_compile: rewrites of the Slang compiler's
// SPIR-V that keep the module's meaning and make it acceptable to every
// Vulkan 1.2 device and to the validation layer this project uses
// (vulkan-validationlayers 1.3.239, whose SPIRV-Tools predate Slang 2026).
// SPIRV-Tools' optimizer has no pass for either rewrite.
#pragma once
#include <cstdint>
#include <vector>

namespace spirv_post_pass {

// 1. OpSource: Slang records SourceLanguage 11 ("Slang"), which older
//    SPIRV-Tools reject ("Invalid source language operand: 11"). The operand
//    is informational only; it becomes 0 (Unknown).
// 2. Workgroup size: `[numthreads(X, Y, 1)]` with specialization constants
//    becomes `OpExecutionModeId LocalSizeId`, which Vulkan allows only with
//    the maintenance4 feature enabled (VUID-RuntimeSpirv-LocalSizeId-06434),
//    and this project's context does not enable it. glslang's equivalent
//    (local_size_x_id) is a `BuiltIn WorkgroupSize` OpSpecConstantComposite,
//    honoured by every Vulkan version; the pass rewrites LocalSizeId into
//    exactly that form (LocalSize 1 1 1 plus the decorated composite), so the
//    host sets the workgroup with specialization constants as for GLSL.
//
// Both throw std::runtime_error naming the problem when the module is
// malformed or not in the form they rewrite.
void patch_source_language(std::vector<std::uint32_t>& words);
void rewrite_local_size_id(std::vector<std::uint32_t>& words);

}  // namespace spirv_post_pass
