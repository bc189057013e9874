#pragma once
#include <cstdint>
#include <span>

#include "bvh/bvh.h"
#include "params/build_config.h"
#include "common/layout.h"

namespace wbvh::cpu {

// Sequential reference of every build stage, following bvh/README.md to the
// letter so that its results equal the device build's (compared by value:
// README.md, Notation). One source file per stage. Every stage expects a
// non-empty mesh (build() checks it).

MortonResult compute_morton(std::span<const gpu::Triangle> triangles);        // morton.cpp
SortResult sort_by_code(std::span<const std::uint32_t> codes);               // sort.cpp
BinaryBvh build_lbvh(std::span<const gpu::Triangle> triangles, const MortonResult& morton,
                     const SortResult& sort);                                  // lbvh.cpp
BinaryBvh build_ploc(std::span<const gpu::Triangle> triangles, const SortResult& sort,
                     std::uint32_t radius);                                    // ploc.cpp
// In place; PLOC++ trees only (README "Treelet restructuring"): treelets of
// `leaves` entries at the nodes with at least `min_triangles` triangles below.
void restructure_treelets(BinaryBvh& bvh, std::uint32_t leaves, std::uint32_t min_triangles);  // treelet.cpp
CollapseResult collapse(const BinaryBvh& bvh, float ct, float ci,
                        std::uint32_t max_leaf_size);                          // collapse.cpp
WideBvh widen(const BinaryBvh& bvh, const CollapseResult& collapsed,
              std::span<const gpu::Triangle> triangles, std::uint32_t arity);  // widen.cpp

struct BuildOutput {
  MortonResult morton;
  SortResult sort;
  BinaryBvh binary;
  CollapseResult collapse;
  WideBvh wide;
};

// All stages for `config` (validated first); throws wbvh::Error for an empty
// mesh or one too large for the leaf reference's 27 bits.
BuildOutput build(std::span<const gpu::Triangle> triangles,
                  const BuildConfig& config);  // build.cpp

}  // namespace wbvh::cpu
