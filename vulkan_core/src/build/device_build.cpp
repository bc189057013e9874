#include "build/device_build.h"

#include <chrono>
#include <cmath>
#include <utility>

#include "build/scan.h"
#include "common/build_params.h"
#include "common/error.h"
#include "device/commands.h"
#include "device/timestamps.h"

namespace wbvh {
namespace {

using gpu::uint;

float from_ordered_bits(std::uint32_t u) {
  const std::uint32_t bits = (u & 0x80000000u) ? (u & 0x7FFFFFFFu) : ~u;
  float f;
  std::memcpy(&f, &bits, 4);
  return f;
}

// Device time of each stage: every submission is bracketed by two
// timestamps and added to the stage it belongs to.
class StageTimer {
 public:
  StageTimer(const Context& context, std::map<std::string, double>& stage_ms)
      : timestamps_(context, 2), stage_ms_(stage_ms) {}
  void begin(Commands& commands) {
    timestamps_.reset(commands);
    timestamps_.write(commands, 0);
  }
  void submit(Commands& commands, const std::string& stage, const std::string& label) {
    timestamps_.write(commands, 1);
    commands.submit_and_wait(label);
    stage_ms_[stage] += timestamps_.elapsed_ms(timestamps_.read(), 0, 1);
  }

 private:
  Timestamps timestamps_;
  std::map<std::string, double>& stage_ms_;
};

struct Pipelines {
  explicit Pipelines(PipelineCache& cache) : cache(cache) {}
  template <class Params>
  const Pipeline& get(const char* shader, std::uint32_t buffers) {
    return cache.get({shader, {}, buffers, sizeof(Params)});
  }
  PipelineCache& cache;
};

}  // namespace

WideBvh DeviceBvh::download() const {
  WideBvh wide;
  wide.arity = arity;
  wide.node_count = node_count;
  wide.nodes = nodes->download_vector<std::uint32_t>(std::size_t(node_count) * gpu::wide_node_words(arity));
  wide.triangles = triangles->download_vector<gpu::Triangle>(triangle_count);
  wide.triangle_ids = triangle_ids->download_vector<std::uint32_t>(triangle_count);
  return wide;
}

DeviceBuildResult build_on_device(const Context& context, PipelineCache& cache,
                                  std::span<const gpu::Triangle> input, const BuildConfig& config,
                                  const DeviceBuildOptions& options) {
  validate(config);
  if (input.empty()) throw Error("cannot build a BVH of zero triangles");
  if (input.size() > gpu::kLeafFirstMask)
    throw Error("the scene has " + std::to_string(input.size()) + " triangles; the node layout addresses at most " +
                std::to_string(gpu::kLeafFirstMask));
  const uint n = static_cast<uint>(input.size());
  const uint node_total = 2 * n - 1;
  const uint arity = config.arity;
  DeviceBuildResult result;
  Pipelines pipelines(cache);
  Commands commands(context);
  StageTimer timer(context, result.stage_ms);
  auto groups = [&](std::uint64_t invocations) { return groups_for(context, invocations); };

  // Long chunks suit CPU drivers (few, sequential invocations); GPUs want
  // many invocations.
  const uint chunk_size = context.properties().deviceType == VK_PHYSICAL_DEVICE_TYPE_CPU ? 1024 : 64;
  const uint chunks = (n + chunk_size - 1) / chunk_size;
  Scanner scanner(context, cache, std::max(n, WBVH_RADIX_DIGITS * chunks));
  Buffer totals(context, 4 * 4, "scan totals");
  Buffer triangles(context, std::uint64_t(n) * sizeof(gpu::Triangle), "triangles");
  triangles.upload(input);

  // 1. Boxes and centroid bounds.
  Buffer boxes(context, std::uint64_t(n) * sizeof(gpu::Aabb), "triangle boxes");
  Buffer bounds(context, 6 * 4, "centroid bounds");
  const std::uint32_t bounds_init[6] = {~0u, ~0u, ~0u, 0u, 0u, 0u};
  bounds.upload(bounds_init, sizeof(bounds_init));
  timer.begin(commands);
  auto g = groups(n);
  commands.dispatch(pipelines.get<gpu::CountParams>("build/triangle_bounds", 3), {&triangles, &boxes, &bounds},
                    gpu::CountParams{n}, g.x, g.y);
  timer.submit(commands, "bounds", "build/triangle_bounds");
  const auto ordered = bounds.download_vector<std::uint32_t>(6);

  // 2. Morton codes; the scale is computed here, correctly rounded, so the
  // CPU reference gets the same codes.
  gpu::MortonParams morton{n};
  float cmin[3], cmax[3], scale[3];
  for (int a = 0; a < 3; ++a) {
    cmin[a] = from_ordered_bits(ordered[a]);
    cmax[a] = from_ordered_bits(ordered[3 + a]);
    const float extent = cmax[a] - cmin[a];
    scale[a] = extent > 0.0f ? 1024.0f / extent : 0.0f;
  }
  morton.cmin_x = cmin[0], morton.cmin_y = cmin[1], morton.cmin_z = cmin[2];
  morton.scale_x = scale[0], morton.scale_y = scale[1], morton.scale_z = scale[2];
  Buffer codes_a(context, std::uint64_t(n) * 4, "morton codes"), codes_b(context, std::uint64_t(n) * 4, "sorted codes");
  Buffer order_a(context, std::uint64_t(n) * 4, "order"), order_b(context, std::uint64_t(n) * 4, "order (scratch)");
  timer.begin(commands);
  commands.dispatch(pipelines.get<gpu::MortonParams>("build/morton", 3), {&boxes, &codes_a, &order_a}, morton, g.x,
                    g.y);
  timer.submit(commands, "morton", "build/morton");
  if (options.keep_intermediates)
    result.morton = MortonResult{{cmin[0], cmin[1], cmin[2], cmax[0], cmax[1], cmax[2]},
                                 codes_a.download_vector<std::uint32_t>(n)};

  // 3. Stable LSD radix sort of (code, index), 8 bits a pass; 30-bit codes
  // take four passes, ending back in the *_a buffers.
  Buffer radix_counts(context, std::uint64_t(WBVH_RADIX_DIGITS) * chunks * 4, "radix counts");
  timer.begin(commands);
  const auto gc = groups(chunks);
  for (uint pass = 0; pass < 4; ++pass) {
    const bool even = pass % 2 == 0;
    const Buffer& keys_in = even ? codes_a : codes_b;
    const Buffer& keys_out = even ? codes_b : codes_a;
    const Buffer& values_in = even ? order_a : order_b;
    const Buffer& values_out = even ? order_b : order_a;
    const gpu::RadixParams radix{n, chunks, chunk_size, pass * WBVH_RADIX_BITS};
    commands.dispatch(pipelines.get<gpu::RadixParams>("build/radix_histogram", 2), {&keys_in, &radix_counts}, radix,
                      gc.x, gc.y);
    commands.barrier();
    scanner.record(commands, radix_counts, WBVH_RADIX_DIGITS * chunks, totals, 0);
    commands.barrier();
    commands.dispatch(pipelines.get<gpu::RadixParams>("build/radix_scatter", 5),
                      {&keys_in, &values_in, &keys_out, &values_out, &radix_counts}, radix, gc.x, gc.y);
    commands.barrier();
  }
  timer.submit(commands, "sort", "build/radix_sort");
  if (options.keep_intermediates) result.sort = SortResult{order_a.download_vector<std::uint32_t>(n)};

  // 4. Binary BVH.
  Buffer nodes(context, std::uint64_t(node_total) * sizeof(gpu::BinaryNode), "binary nodes");
  Buffer parents(context, std::uint64_t(node_total) * 4, "parents");
  const std::string builder_stage = to_string(config.builder);
  timer.begin(commands);
  commands.dispatch(pipelines.get<gpu::CountParams>("build/leaves", 3), {&boxes, &order_a, &nodes},
                    gpu::CountParams{n}, g.x, g.y);
  commands.barrier();
  uint root = 0;
  if (n > 1 && config.builder == Builder::kLbvh) {
    const auto gi = groups(n - 1);
    commands.dispatch(pipelines.get<gpu::CountParams>("build/lbvh", 3), {&codes_a, &nodes, &parents},
                      gpu::CountParams{n}, gi.x, gi.y);
    root = n;
    timer.submit(commands, builder_stage, "build/lbvh");
  } else if (n > 1) {
    Buffer clusters_a(context, std::uint64_t(n) * 4, "clusters"), clusters_b(context, std::uint64_t(n) * 4, "clusters (next)");
    Buffer nearest(context, std::uint64_t(n) * 4, "nearest neighbours");
    Buffer creates(context, std::uint64_t(n) * 4, "merge flags"), keeps(context, std::uint64_t(n) * 4, "keep flags");
    commands.dispatch(pipelines.get<gpu::CountParams>("build/iota", 1), {&clusters_a}, gpu::CountParams{n}, g.x, g.y);
    commands.barrier();
    uint clusters = n, next_node = n;
    Buffer* current = &clusters_a;
    Buffer* next = &clusters_b;
    while (clusters > 1) {
      const gpu::PlocParams ploc{clusters, config.ploc_radius, next_node};
      const auto gp = groups(clusters);
      commands.dispatch(pipelines.get<gpu::PlocParams>("build/ploc_nearest", 3), {current, &nodes, &nearest}, ploc,
                        gp.x, gp.y);
      commands.barrier();
      commands.dispatch(pipelines.get<gpu::PlocParams>("build/ploc_flags", 3), {&nearest, &creates, &keeps}, ploc,
                        gp.x, gp.y);
      commands.barrier();
      scanner.record(commands, creates, clusters, totals, 0);
      commands.barrier();
      scanner.record(commands, keeps, clusters, totals, 1);
      commands.barrier();
      commands.dispatch(pipelines.get<gpu::PlocParams>("build/ploc_compact", 6),
                        {current, &nearest, &creates, &keeps, &nodes, next}, ploc, gp.x, gp.y);
      commands.barrier();
      timer.submit(commands, builder_stage, "build/ploc iteration " + std::to_string(result.ploc_iterations));
      timer.begin(commands);
      const auto counts = totals.download_vector<std::uint32_t>(2);
      if (counts[0] == 0) throw Error("internal: PLOC++ iteration made no merge");
      next_node += counts[0];
      clusters = counts[1];
      std::swap(current, next);
      ++result.ploc_iterations;
    }
    root = node_total - 1;
    const auto gi = groups(n - 1);
    commands.dispatch(pipelines.get<gpu::CountParams>("build/parents", 2), {&nodes, &parents}, gpu::CountParams{n},
                      gi.x, gi.y);
    timer.submit(commands, builder_stage, "build/parents");
  } else {
    timer.submit(commands, builder_stage, "build/leaves");
  }

  // 5. Leaf collapse (and the LBVH's boxes), bottom-up.
  Buffer visits(context, std::uint64_t(n) * 4, "visit counters");
  Buffer costs(context, std::uint64_t(node_total) * 4, "SAH costs");
  Buffer prim_counts(context, std::uint64_t(node_total) * 4, "triangle counts");
  Buffer collapsible(context, std::uint64_t(node_total) * 4, "collapse flags");
  Buffer counters(context, 4, "openable count");
  timer.begin(commands);
  commands.fill(visits, 0);
  commands.fill(counters, 0);
  commands.barrier();
  const gpu::CollapseParams collapse{n, root, config.ct, config.ci, config.max_leaf_size};
  commands.dispatch(pipelines.get<gpu::CollapseParams>("build/collapse", 7),
                    {&nodes, &parents, &visits, &costs, &prim_counts, &collapsible, &counters}, collapse, g.x, g.y);
  timer.submit(commands, "collapse", "build/collapse");
  const uint openable = counters.download_vector<std::uint32_t>(1)[0];
  if (options.keep_intermediates) {
    result.binary = BinaryBvh{nodes.download_vector<gpu::BinaryNode>(node_total), root, n, result.ploc_iterations};
    result.collapse = CollapseResult{collapsible.download_vector<std::uint32_t>(node_total),
                                     prim_counts.download_vector<std::uint32_t>(node_total),
                                     costs.download_vector<float>(node_total)};
  }

  // 6. Wide conversion and layout, one level per submission (top down): it
  // needs no invocation to wait on another, so it completes on any device.
  const uint capacity = openable + 1;  // every wide node but the root is an openable binary node
  DeviceBvh& bvh = result.bvh;
  bvh.arity = arity;
  bvh.triangle_count = n;
  bvh.nodes.emplace(context, std::uint64_t(capacity) * gpu::wide_node_bytes(arity), "wide nodes");
  bvh.triangles.emplace(context, std::uint64_t(n) * sizeof(gpu::Triangle), "reordered triangles");
  bvh.triangle_ids.emplace(context, std::uint64_t(n) * 4, "triangle ids");
  Buffer level_a(context, std::uint64_t(capacity) * 8, "widen level"), level_b(context, std::uint64_t(capacity) * 8, "widen level (next)");
  Buffer children(context, std::uint64_t(capacity) * arity * 4, "wide children");
  Buffer internal_counts(context, std::uint64_t(capacity) * 4, "internal child counts");
  Buffer triangle_counts(context, std::uint64_t(capacity) * 4, "leaf triangle counts");
  const std::uint32_t root_entry[2] = {root, 0};
  level_a.upload(root_entry, sizeof(root_entry));
  Buffer* level = &level_a;
  Buffer* next_level = &level_b;
  uint entries = 1, next_base = 1, triangle_base = 0;
  while (entries > 0) {
    const gpu::WidenParams widen{entries, arity, n, next_base, triangle_base};
    const auto ge = groups(entries);
    timer.begin(commands);
    commands.dispatch(pipelines.get<gpu::WidenParams>("build/widen_children", 7),
                      {level, &nodes, &collapsible, &prim_counts, &children, &internal_counts, &triangle_counts},
                      widen, ge.x, ge.y);
    commands.barrier();
    scanner.record(commands, internal_counts, entries, totals, 0);
    commands.barrier();
    scanner.record(commands, triangle_counts, entries, totals, 1);
    commands.barrier();
    commands.dispatch(pipelines.get<gpu::WidenParams>("build/widen_write", 12),
                      {level, &nodes, &collapsible, &prim_counts, &children, &internal_counts, &triangle_counts,
                       next_level, &*bvh.nodes, &triangles, &*bvh.triangles, &*bvh.triangle_ids},
                      widen, ge.x, ge.y);
    timer.submit(commands, "widen", "build/widen level " + std::to_string(result.widen_levels));
    const auto counts = totals.download_vector<std::uint32_t>(2);
    entries = counts[0];
    next_base += counts[0];
    triangle_base += counts[1];
    std::swap(level, next_level);
    ++result.widen_levels;
    if (next_base > capacity) throw Error("internal: wide conversion made more nodes than openable binary nodes");
  }
  if (triangle_base != n)
    throw Error("internal: wide leaves hold " + std::to_string(triangle_base) + " of " + std::to_string(n) +
                " triangles");
  bvh.node_count = next_base;

  double total = 0;
  for (const auto& [stage, ms] : result.stage_ms) total += ms;
  result.stage_ms["total"] = total;
  return result;
}

}  // namespace wbvh
