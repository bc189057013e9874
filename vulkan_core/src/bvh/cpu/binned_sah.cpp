#include "bvh/cpu/binned_sah.h"

#include <algorithm>
#include <array>
#include <limits>
#include <utility>

#include "bvh/cpu/aabb.h"

namespace wbvh::cpu {
namespace {

constexpr std::uint32_t kBins = 32;

// Triangles are partitioned in place with their box and centroid, so every
// pass over a range reads memory sequentially.
struct Prim {
  gpu::Aabb box;
  float centroid[3];
  std::uint32_t id;
};

gpu::Aabb point_box(const float p[3]) { return {p[0], p[1], p[2], p[0], p[1], p[2]}; }
float axis_min(const gpu::Aabb& b, int axis) { return (&b.min_x)[axis]; }
float axis_max(const gpu::Aabb& b, int axis) { return (&b.max_x)[axis]; }

// Maps a centroid coordinate to its bin, with the same float expression
// during binning and partitioning so both agree.
struct AxisBinning {
  float origin = 0;
  float scale = 0;  // 0: the axis has no extent and is not split
  std::uint32_t bin(float c) const {
    const float t = (c - origin) * scale;
    return t < float(kBins - 1) ? static_cast<std::uint32_t>(t) : kBins - 1;
  }
};

struct Bin {
  gpu::Aabb box = kEmptyAabb;
  std::uint32_t count = 0;
};

// A range of prims and the union of their boxes.
struct Range {
  std::size_t begin = 0, end = 0;
  gpu::Aabb box = kEmptyAabb;
};

struct Split {
  int axis = -1;  // -1: no binned split; halve the range
  std::uint32_t last_left_bin = 0;
  double cost = std::numeric_limits<double>::infinity();
  Bin left, right;  // unions of the bins on either side
};

class BinnedSahBuilder {
 public:
  explicit BinnedSahBuilder(std::span<const gpu::Triangle> triangles) : prims_(triangles.size()) {
    for (std::size_t i = 0; i < prims_.size(); ++i) {
      const gpu::Aabb b = triangle_box(triangles[i]);
      prims_[i] = {b,
                   {(b.min_x + b.max_x) * 0.5f, (b.min_y + b.max_y) * 0.5f,
                    (b.min_z + b.max_z) * 0.5f},
                   static_cast<std::uint32_t>(i)};
    }
  }

  BinaryBvh run() {
    const std::size_t n = prims_.size();
    BinaryBvh bvh;
    bvh.leaf_count = static_cast<std::uint32_t>(n);
    bvh.nodes.resize(2 * n - 1);
    bvh.root = n == 1 ? 0 : static_cast<std::uint32_t>(n);
    std::uint32_t next_internal = bvh.root + 1;
    std::vector<std::pair<Range, std::uint32_t>> stack{{bounds(0, n), bvh.root}};
    while (!stack.empty()) {
      const auto [range, node] = stack.back();
      stack.pop_back();
      if (range.end - range.begin == 1) {
        bvh.nodes[node] = make_node(range.box, prims_[range.begin].id, gpu::kInvalidIndex);
        continue;
      }
      const auto [left_range, right_range] = split(range);
      // A single triangle is the leaf of its position; larger ranges get
      // internal nodes.
      auto child = [&](const Range& r) {
        return r.end - r.begin == 1 ? static_cast<std::uint32_t>(r.begin) : next_internal++;
      };
      const std::uint32_t left = child(left_range);
      const std::uint32_t right = child(right_range);
      bvh.nodes[node] = make_node(range.box, left, right);
      stack.emplace_back(right_range, right);
      stack.emplace_back(left_range, left);
    }
    return bvh;
  }

 private:
  Range bounds(std::size_t begin, std::size_t end) const {
    Range r{begin, end};
    for (std::size_t p = begin; p < end; ++p) r.box = box_union(r.box, prims_[p].box);
    return r;
  }

  // Partitions the range at the cheapest of the 3 * 31 bin planes, or in the
  // middle where no plane separates the centroids.
  std::pair<Range, Range> split(const Range& range) {
    gpu::Aabb centroids = kEmptyAabb;
    for (std::size_t p = range.begin; p < range.end; ++p) {
      centroids = box_union(centroids, point_box(prims_[p].centroid));
    }
    std::array<AxisBinning, 3> binning;
    for (int axis = 0; axis < 3; ++axis) {
      const float extent = axis_max(centroids, axis) - axis_min(centroids, axis);
      binning[axis] = {axis_min(centroids, axis), extent > 0 ? float(kBins) / extent : 0.0f};
    }
    std::array<std::array<Bin, kBins>, 3> bins{};
    for (std::size_t p = range.begin; p < range.end; ++p) {
      const Prim& prim = prims_[p];
      for (int axis = 0; axis < 3; ++axis) {
        Bin& bin = bins[axis][binning[axis].bin(prim.centroid[axis])];
        bin.box = box_union(bin.box, prim.box);
        ++bin.count;
      }
    }
    Split best;
    for (int axis = 0; axis < 3; ++axis) {
      if (binning[axis].scale != 0) consider_splits(bins[axis], axis, best);
    }
    if (best.axis < 0) {
      const std::size_t mid = range.begin + (range.end - range.begin) / 2;
      return {bounds(range.begin, mid), bounds(mid, range.end)};
    }
    const AxisBinning& b = binning[best.axis];
    const auto mid = std::partition(prims_.begin() + range.begin, prims_.begin() + range.end,
                                    [&](const Prim& prim) {
                                      return b.bin(prim.centroid[best.axis]) <= best.last_left_bin;
                                    });
    const auto mid_index = static_cast<std::size_t>(mid - prims_.begin());
    return {Range{range.begin, mid_index, best.left.box},
            Range{mid_index, range.end, best.right.box}};
  }

  static Bin merge(const Bin& a, const Bin& b) {
    return {box_union(a.box, b.box), a.count + b.count};
  }

  // Sweeps the planes between bins; keeps the first cheapest split that
  // leaves triangles on both sides.
  static void consider_splits(const std::array<Bin, kBins>& bins, int axis, Split& best) {
    std::array<Bin, kBins> right;  // right[b] = union of bins b..31
    right[kBins - 1] = bins[kBins - 1];
    for (std::uint32_t b = kBins - 1; b-- > 0;) right[b] = merge(bins[b], right[b + 1]);
    Bin left;
    for (std::uint32_t b = 0; b + 1 < kBins; ++b) {
      left = merge(left, bins[b]);
      if (left.count == 0 || right[b + 1].count == 0) continue;
      const double cost = double(area(left.box)) * left.count +
                          double(area(right[b + 1].box)) * right[b + 1].count;
      if (cost < best.cost) best = {axis, b, cost, left, right[b + 1]};
    }
  }

  std::vector<Prim> prims_;  // in the builder's final order once run() is done
};

}  // namespace

BinaryBvh build_binned_sah(std::span<const gpu::Triangle> triangles) {
  return BinnedSahBuilder(triangles).run();
}

}  // namespace wbvh::cpu
