#include "spirv_post_pass.h"

#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <utility>

namespace spirv_post_pass {
namespace {

namespace spv {
constexpr std::uint32_t kOpSource = 3, kOpTypeInt = 21, kOpTypeVector = 23, kOpConstant = 43,
                        kOpSpecConstant = 50, kOpSpecConstantComposite = 51, kOpFunction = 54,
                        kOpDecorate = 71, kOpExecutionMode = 16, kOpExecutionModeId = 331;
constexpr std::uint32_t kSourceLanguageSlang = 11, kSourceLanguageUnknown = 0;
constexpr std::uint32_t kModeLocalSize = 17, kModeLocalSizeId = 38;
constexpr std::uint32_t kDecorationBuiltIn = 11, kBuiltInWorkgroupSize = 25;
constexpr std::uint32_t word(std::uint32_t opcode, std::uint32_t count) { return (count << 16) | opcode; }
}  // namespace spv

struct Instruction {
  std::size_t at;  // index of the first word
  std::uint32_t opcode, count;
};

std::vector<Instruction> instructions(const std::vector<std::uint32_t>& w) {
  std::vector<Instruction> out;
  for (std::size_t i = 5; i < w.size();) {
    const std::uint32_t count = w[i] >> 16;
    if (count == 0 || i + count > w.size())
      throw std::runtime_error("malformed SPIR-V at word " + std::to_string(i));
    out.push_back({i, w[i] & 0xFFFFu, count});
    i += count;
  }
  return out;
}

}  // namespace

void patch_source_language(std::vector<std::uint32_t>& w) {
  for (const auto& in : instructions(w))
    if (in.opcode == spv::kOpSource && in.count >= 2 && w[in.at + 1] == spv::kSourceLanguageSlang)
      w[in.at + 1] = spv::kSourceLanguageUnknown;
}

void rewrite_local_size_id(std::vector<std::uint32_t>& w) {
  auto list = instructions(w);
  const Instruction* mode = nullptr;
  for (const auto& in : list)
    if (in.opcode == spv::kOpExecutionModeId && in.count == 6 && w[in.at + 2] == spv::kModeLocalSizeId) {
      if (mode) {
        throw std::runtime_error("more than one LocalSizeId entry point; not supported");
      }
      mode = &in;
    }
  if (!mode) return;
  const std::uint32_t ids[3] = {w[mode->at + 3], w[mode->at + 4], w[mode->at + 5]};

  // Types and definitions of the three size operands.
  std::uint32_t uint_type = 0, uvec3_type = 0;
  const Instruction* first_decorate = nullptr;
  const Instruction* first_function = nullptr;
  struct Def {
    std::uint32_t opcode = 0, type = 0, value = 0;
  } defs[3];
  for (const auto& in : list) {
    if (in.opcode == spv::kOpTypeInt && in.count == 4 && w[in.at + 2] == 32 && w[in.at + 3] == 0)
      uint_type = w[in.at + 1];
    if (in.opcode == spv::kOpDecorate && !first_decorate) first_decorate = &in;
    if (in.opcode == spv::kOpFunction && !first_function) first_function = &in;
    if ((in.opcode == spv::kOpConstant || in.opcode == spv::kOpSpecConstant) && in.count == 4)
      for (int k = 0; k < 3; ++k)
        if (w[in.at + 2] == ids[k]) defs[k] = {in.opcode, w[in.at + 1], w[in.at + 3]};
  }
  for (const auto& in : list)
    if (in.opcode == spv::kOpTypeVector && in.count == 4 && w[in.at + 2] == uint_type && w[in.at + 3] == 3)
      uvec3_type = w[in.at + 1];
  if (!uint_type || !first_function) {
    throw std::runtime_error("LocalSizeId without a 32-bit uint type; cannot rewrite");
  }

  std::uint32_t bound = w[3];
  std::vector<std::uint32_t> globals;  // inserted before the first OpFunction
  if (!uvec3_type) {
    uvec3_type = bound++;
    globals.insert(globals.end(), {spv::word(spv::kOpTypeVector, 4), uvec3_type, uint_type, 3});
  }
  std::uint32_t parts[3];
  for (int k = 0; k < 3; ++k) {
    if (defs[k].opcode == 0)
      throw std::runtime_error("workgroup size operand %" + std::to_string(ids[k]) + " is not a 32-bit constant");
    if (defs[k].type == uint_type) {
      parts[k] = ids[k];
    } else if (defs[k].opcode == spv::kOpConstant) {  // e.g. the literal 1 typed as int
      parts[k] = bound++;
      globals.insert(globals.end(), {spv::word(spv::kOpConstant, 4), uint_type, parts[k], defs[k].value});
    } else
      throw std::runtime_error("declare workgroup-size specialization constants as uint");
  }
  const std::uint32_t composite = bound++;
  globals.insert(globals.end(),
                 {spv::word(spv::kOpSpecConstantComposite, 6), uvec3_type, composite, parts[0], parts[1], parts[2]});
  const std::vector<std::uint32_t> decoration{spv::word(spv::kOpDecorate, 4), composite, spv::kDecorationBuiltIn,
                                              spv::kBuiltInWorkgroupSize};
  // OpExecutionModeId %entry LocalSizeId x y z -> OpExecutionMode %entry LocalSize 1 1 1
  const std::vector<std::uint32_t> local_size{spv::word(spv::kOpExecutionMode, 6), w[mode->at + 1],
                                              spv::kModeLocalSize, 1, 1, 1};

  const std::size_t mode_at = mode->at, function_at = first_function->at;
  const std::size_t decorate_at = first_decorate ? first_decorate->at : function_at;
  // Rebuild back to front so earlier offsets stay valid.
  std::vector<std::uint32_t> out(w.begin(), w.begin() + static_cast<std::ptrdiff_t>(mode_at));
  out.insert(out.end(), local_size.begin(), local_size.end());
  std::size_t i = mode_at + 6;
  auto copy_to = [&](std::size_t end) {
    out.insert(out.end(), w.begin() + static_cast<std::ptrdiff_t>(i), w.begin() + static_cast<std::ptrdiff_t>(end));
    i = end;
  };
  if (decorate_at < mode_at)
    throw std::runtime_error("unexpected SPIR-V section order");
  copy_to(decorate_at);
  out.insert(out.end(), decoration.begin(), decoration.end());
  copy_to(function_at);
  out.insert(out.end(), globals.begin(), globals.end());
  copy_to(w.size());
  out[3] = bound;
  w = std::move(out);
}

}  // namespace spirv_post_pass
