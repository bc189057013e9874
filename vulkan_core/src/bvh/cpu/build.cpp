#include <string>

#include "bvh/cpu/reference.h"
#include "common/error.h"

namespace wbvh::cpu {

BuildOutput build(std::span<const gpu::Triangle> triangles, const BuildConfig& config) {
  validate(config);
  if (triangles.empty()) throw Error("cannot build a BVH over a mesh with no triangles");
  // A leaf reference's first triangle has 27 bits.
  if (triangles.size() > std::size_t{gpu::kLeafFirstMask} + 1) {
    throw Error("mesh has " + std::to_string(triangles.size()) + " triangles; at most " +
                std::to_string(std::size_t{gpu::kLeafFirstMask} + 1) + " fit the BVH layout");
  }
  BuildOutput out;
  out.morton = compute_morton(triangles);
  out.sort = sort_by_code(out.morton.codes);
  if (config.builder == Builder::kPloc) {
    out.binary = build_ploc(triangles, out.sort, config.ploc_radius);
    restructure_treelets(out.binary, config.treelet_leaves, config.treelet_min_triangles);
  } else {
    out.binary = build_lbvh(triangles, out.morton, out.sort);
  }
  out.collapse = collapse(out.binary, config.ct, config.ci, config.max_leaf_size);
  out.wide = widen(out.binary, out.collapse, triangles, config.arity);
  return out;
}

}  // namespace wbvh::cpu
