#pragma once
#include <cstdint>
#include <string>

#include "bvh/params.h"  // the build kernels' defaults (shaders/)
#include "params/enum_names.h"

namespace wbvh {

enum class Builder { kPloc, kLbvh };
inline constexpr EnumName<Builder> kBuilderNames[] = {{Builder::kPloc, "ploc"}, {Builder::kLbvh, "lbvh"}};

// Parameters of one BVH build. Defaults are the paper's (but for the treelet
// restructuring, bvh/README.md); the allowed values
// are in the parameter table (params/parameters.h).
struct BuildConfig {
  Builder builder = Builder::kPloc;
  std::uint32_t arity = WBVH_DEFAULT_ARITY;  // 2, 4, 6 or 8
  float ct = 2.0f;                  // SAH traversal cost c_t (leaf collapse)
  float ci = 2.0f;                  // SAH intersection cost c_i per triangle
  std::uint32_t ploc_radius = WBVH_DEFAULT_PLOC_RADIUS;  // PLOC++ search radius r
  std::uint32_t max_leaf_size = 15; // at most 15: the leaf reference has 4 count bits
  // PLOC++ trees' treelet restructuring (bvh/README.md): entries per treelet,
  // 3 to 7, or 0 for none (the tree as PLOC++ built it, the paper's); only at
  // the nodes with at least treelet_min_triangles triangles below them. The
  // defaults, 7 from 64, keep the SAH within 10% of a binned SAH build's.
  std::uint32_t treelet_leaves = WBVH_DEFAULT_TREELET_LEAVES;
  std::uint32_t treelet_min_triangles = WBVH_DEFAULT_TREELET_MIN_TRIANGLES;

  bool operator==(const BuildConfig&) const = default;
};

std::string to_string(Builder b);
Builder builder_from_string(const std::string& name);  // throws wbvh::Error
void validate(const BuildConfig& config);              // against the parameter table; throws wbvh::Error naming the flag

}  // namespace wbvh
