#include "bvh/device_build.h"

#include <algorithm>
#include <array>
#include <bit>
#include <chrono>
#include <cstring>
#include <utility>

#include "bvh/scan.h"
#include "common/statistics.h"
#include "bvh/params.h"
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
// timestamps and added to the stage it belongs to; so are the dispatches,
// fence waits and readbacks since the previous account().
class StageTimer {
 public:
  StageTimer(const Context& context, DeviceBuildResult& result)
      : context_(context), timestamps_(context, 2), result_(result), mark_(context.activity()) {}
  void begin(Commands& commands) {
    timestamps_.reset(commands);
    timestamps_.write(commands, 0);
  }
  void submit(Commands& commands, const std::string& stage, const std::string& label) {
    timestamps_.write(commands, 1);
    commands.submit_and_wait(label);
    result_.stage_ms[stage] += timestamps_.elapsed_ms(timestamps_.read(), 0, 1);
    account(stage);
  }
  void account(const std::string& stage) {
    const DeviceActivity now = context_.activity();
    StageActivity& a = result_.activity[stage];
    a.host_syncs += now.fence_waits - mark_.fence_waits;
    a.readbacks += now.readbacks - mark_.readbacks;
    a.dispatches += now.dispatches - mark_.dispatches;
    mark_ = now;
  }
  // Leaves what happened since the last account() out (the intermediates
  // tests download, which a build does not need).
  void skip() { mark_ = context_.activity(); }

 private:
  const Context& context_;
  Timestamps timestamps_;
  DeviceBuildResult& result_;
  DeviceActivity mark_;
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
  StageTimer timer(context, result);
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
  commands.dispatch(pipelines.get<gpu::CountParams>("bvh/triangle_bounds", 3), {&triangles, &boxes, &bounds},
                    gpu::CountParams{n}, g.x, g.y);
  timer.submit(commands, "bounds", "bvh/triangle_bounds");
  const auto ordered = bounds.download_vector<std::uint32_t>(6);
  timer.account("bounds");

  // 2. Morton codes; the scale is computed here, correctly rounded, so the
  // CPU reference gets the same codes.
  float cmin[3], cmax[3], scale[3];
  for (int a = 0; a < 3; ++a) {
    cmin[a] = from_ordered_bits(ordered[a]);
    cmax[a] = from_ordered_bits(ordered[3 + a]);
    const float extent = cmax[a] - cmin[a];
    scale[a] = extent > 0.0f ? 1024.0f / extent : 0.0f;
  }
  const gpu::MortonParams morton{n, cmin[0], cmin[1], cmin[2], scale[0], scale[1], scale[2]};
  Buffer codes_a(context, std::uint64_t(n) * 4, "morton codes"), codes_b(context, std::uint64_t(n) * 4, "sorted codes");
  Buffer order_a(context, std::uint64_t(n) * 4, "order"), order_b(context, std::uint64_t(n) * 4, "order (scratch)");
  timer.begin(commands);
  commands.dispatch(pipelines.get<gpu::MortonParams>("bvh/morton", 3), {&boxes, &codes_a, &order_a}, morton, g.x,
                    g.y);
  timer.submit(commands, "morton", "bvh/morton");
  if (options.keep_intermediates)
    result.morton = MortonResult{{cmin[0], cmin[1], cmin[2], cmax[0], cmax[1], cmax[2]},
                                 codes_a.download_vector<std::uint32_t>(n)};
  timer.skip();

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
    commands.dispatch(pipelines.get<gpu::RadixParams>("bvh/radix_histogram", 2), {&keys_in, &radix_counts}, radix,
                      gc.x, gc.y);
    commands.barrier();
    scanner.record(commands, radix_counts, WBVH_RADIX_DIGITS * chunks, totals, 0);
    commands.barrier();
    commands.dispatch(pipelines.get<gpu::RadixParams>("bvh/radix_scatter", 5),
                      {&keys_in, &values_in, &keys_out, &values_out, &radix_counts}, radix, gc.x, gc.y);
    commands.barrier();
  }
  timer.submit(commands, "sort", "bvh/radix_sort");
  if (options.keep_intermediates) result.sort = SortResult{order_a.download_vector<std::uint32_t>(n)};
  timer.skip();

  // 4. Binary BVH and its leaf collapse (bvh/README.md, step 4): PLOC++
  // computes the collapse as it creates the nodes (children first), the
  // LBVH bottom-up in a pass of its own.
  Buffer nodes(context, std::uint64_t(node_total) * sizeof(gpu::BinaryNode), "binary nodes");
  Buffer collapse(context, std::uint64_t(node_total) * 8, "leaf-collapse values");
  Buffer counters(context, 4, "openable count");
  Buffer clusters_a(context, std::uint64_t(n) * 4, "clusters");
  const std::string builder_stage = to_string(config.builder);
  timer.begin(commands);
  commands.fill(counters, 0);
  commands.dispatch(pipelines.get<gpu::LeafParams>("bvh/leaves", 5),
                    {&boxes, &order_a, &nodes, &collapse, &clusters_a}, gpu::LeafParams{n, config.ci}, g.x, g.y);
  commands.barrier();
  uint root = 0;
  if (n > 1 && config.builder == Builder::kLbvh) {
    Buffer parents(context, std::uint64_t(node_total) * 4, "parents");
    Buffer visits(context, std::uint64_t(n) * 4, "visit counters");
    commands.fill(visits, 0);
    const auto gi = groups(n - 1);
    commands.dispatch(pipelines.get<gpu::CountParams>("bvh/lbvh", 3), {&codes_a, &nodes, &parents},
                      gpu::CountParams{n}, gi.x, gi.y);
    root = n;
    timer.submit(commands, builder_stage, "bvh/lbvh");
    timer.begin(commands);
    commands.dispatch(pipelines.get<gpu::CollapseParams>("bvh/collapse", 5),
                      {&nodes, &parents, &visits, &collapse, &counters},
                      gpu::CollapseParams{n, root, config.ct, config.ci, config.max_leaf_size}, g.x, g.y);
    timer.submit(commands, "collapse", "bvh/collapse");
  } else if (n > 1) {
    // Stripes of consecutive positions per invocation (ploc_*.comp): long
    // ones on CPU drivers, whose lanes run in order anyway and pay for
    // every invocation; short ones give a GPU enough invocations.
    const bool cpu_driver = context.properties().deviceType == VK_PHYSICAL_DEVICE_TYPE_CPU;
    const uint stripe = std::max(config.ploc_radius, cpu_driver ? 128u : 16u);
    Buffer clusters_b(context, std::uint64_t(n) * 4, "clusters (next)");
    Buffer nearest(context, std::uint64_t(n) * 4, "nearest neighbours");
    const uint max_stripes = (n + stripe - 1) / stripe;
    Buffer creators(context, std::uint64_t(max_stripes) * 4, "creators per stripe");
    Buffer crossing(context, std::uint64_t(max_stripes) * 4, "crossing pairs per stripe");
    Buffer merges(context, std::uint64_t(n / 2) * 8, "merged pairs");
    const Pipeline& nearest_pipeline =
        cache.get({"bvh/ploc_nearest", {config.ploc_radius}, 3, sizeof(gpu::PlocParams)});
    uint clusters = n, next_node = n;
    Buffer* current = &clusters_a;
    Buffer* next = &clusters_b;
    while (clusters > 1) {
      const gpu::PlocParams ploc{clusters, stripe, next_node, config.ct, config.ci, config.max_leaf_size};
      const uint stripes = (clusters + stripe - 1) / stripe;
      const auto gs = groups_for(context, stripes, WBVH_STRIPE_WORKGROUP);
      commands.dispatch(nearest_pipeline, {current, &nodes, &nearest}, ploc, gs.x, gs.y);
      commands.barrier();
      commands.dispatch(pipelines.get<gpu::PlocParams>("bvh/ploc_counts", 3), {&nearest, &creators, &crossing},
                        ploc, gs.x, gs.y);
      commands.barrier();
      scanner.record(commands, creators, stripes, totals, 0);
      commands.barrier();
      commands.dispatch(pipelines.get<gpu::PlocParams>("bvh/ploc_compact", 6),
                        {current, &nearest, &creators, &crossing, &merges, next}, ploc, gs.x, gs.y);
      commands.barrier();
      timer.submit(commands, builder_stage, "bvh/ploc iteration " + std::to_string(result.ploc_iterations));
      timer.begin(commands);
      const uint made = totals.download_vector<std::uint32_t>(1)[0];
      if (made == 0) throw Error("internal: PLOC++ iteration made no merge");
      // The new nodes, sized by that count: first in the next submission.
      const auto gm = groups(made);
      commands.dispatch(pipelines.get<gpu::PlocParams>("bvh/ploc_merge", 4),
                        {&merges, &nodes, &collapse, &counters},
                        gpu::PlocParams{made, stripe, next_node, config.ct, config.ci, config.max_leaf_size}, gm.x,
                        gm.y);
      commands.barrier();
      next_node += made;
      clusters -= made;
      std::swap(current, next);
      ++result.ploc_iterations;
    }
    root = node_total - 1;
    timer.submit(commands, builder_stage, "bvh/ploc");
  } else {
    timer.submit(commands, builder_stage, "bvh/leaves");
  }
  result.stage_ms.try_emplace("collapse", 0.0);  // PLOC++: inside its own stage
  const uint openable = counters.download_vector<std::uint32_t>(1)[0];
  timer.account(builder_stage);
  if (options.keep_intermediates) {
    result.binary = BinaryBvh{nodes.download_vector<gpu::BinaryNode>(node_total), root, n, result.ploc_iterations};
    CollapseResult& c = result.collapse.emplace();
    for (const auto& [cost_bits, count] : collapse.download_vector<std::array<std::uint32_t, 2>>(node_total)) {
      c.collapsible.push_back((count & WBVH_COLLAPSIBLE) != 0 ? 1 : 0);
      c.prim_count.push_back(count & ~WBVH_COLLAPSIBLE);
      c.cost.push_back(std::bit_cast<float>(cost_bits));
    }
    timer.skip();
  }

  // 5. Wide conversion and layout, one level per submission (top down), then
  // the triangles: no invocation waits on another, so it completes on any
  // device.
  const uint capacity = openable + 1;  // every wide node but the root is an openable binary node
  DeviceBvh& bvh = result.bvh;
  bvh.arity = arity;
  bvh.triangle_count = n;
  bvh.nodes.emplace(context, std::uint64_t(capacity) * gpu::wide_node_bytes(arity), "wide nodes");
  bvh.triangles.emplace(context, std::uint64_t(n) * sizeof(gpu::Triangle), "reordered triangles");
  bvh.triangle_ids.emplace(context, std::uint64_t(n) * 4, "triangle ids");
  Buffer level_a(context, std::uint64_t(capacity) * 8, "widen level"), level_b(context, std::uint64_t(capacity) * 8, "widen level (next)");
  Buffer children(context, std::uint64_t(capacity) * arity * 8, "wide children");
  Buffer internal_counts(context, std::uint64_t(capacity) * 4, "internal child counts");
  Buffer triangle_counts(context, std::uint64_t(capacity) * 4, "leaf triangle counts");
  Buffer leaf_roots(context, std::uint64_t(n) * 4, "leaf roots");
  const std::uint32_t root_entry[2] = {root, 0};
  level_a.upload(root_entry, sizeof(root_entry));
  const Pipeline& widen_children = cache.get({"bvh/widen_children", {arity}, 7, sizeof(gpu::WidenParams)});
  const Pipeline& widen_write = cache.get({"bvh/widen_write", {arity}, 7, sizeof(gpu::WidenParams)});
  Buffer* level = &level_a;
  Buffer* next_level = &level_b;
  uint entries = 1, next_base = 1, triangle_base = 0;
  timer.begin(commands);
  commands.fill(leaf_roots, gpu::kInvalidIndex);
  commands.barrier();
  while (entries > 0) {
    const gpu::WidenParams widen{entries, n, next_base, triangle_base};
    const auto ge = groups(entries);
    commands.dispatch(widen_children,
                      {level, &nodes, &collapse, &children, &internal_counts, &triangle_counts, &*bvh.nodes}, widen,
                      ge.x, ge.y);
    commands.barrier();
    scanner.record(commands, internal_counts, entries, totals, 0);
    commands.barrier();
    scanner.record(commands, triangle_counts, entries, totals, 1);
    commands.barrier();
    commands.dispatch(widen_write,
                      {level, &children, &internal_counts, &triangle_counts, next_level, &*bvh.nodes, &leaf_roots},
                      widen, ge.x, ge.y);
    commands.barrier();
    timer.submit(commands, "widen", "bvh/widen level " + std::to_string(result.widen_levels));
    timer.begin(commands);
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
  commands.dispatch(pipelines.get<gpu::CountParams>("bvh/leaf_triangles", 6),
                    {&leaf_roots, &nodes, &collapse, &triangles, &*bvh.triangles, &*bvh.triangle_ids},
                    gpu::CountParams{n}, g.x, g.y);
  timer.submit(commands, "widen", "bvh/leaf_triangles");

  double total = 0;
  for (const auto& [stage, ms] : result.stage_ms) total += ms;
  result.stage_ms["total"] = total;
  StageActivity all;
  for (const auto& [stage, a] : result.activity) {
    all.host_syncs += a.host_syncs;
    all.readbacks += a.readbacks;
    all.dispatches += a.dispatches;
  }
  result.activity["total"] = all;
  return result;
}

TimedBuild build_timed(const Context& context, PipelineCache& pipelines, std::span<const gpu::Triangle> triangles,
                       const BuildConfig& config, std::uint32_t warm_builds, bool keep_intermediates) {
  BuildTiming timing;
  std::optional<DeviceBuildResult> last;
  for (std::uint32_t b = 0; b <= warm_builds; ++b) {
    last.reset();  // its buffers go before the next build's
    const auto start = std::chrono::steady_clock::now();
    last.emplace(build_on_device(context, pipelines, triangles, config,
                                 {.keep_intermediates = keep_intermediates && b == warm_builds}));
    const double host_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
    if (b == 0) {
      timing.cold_host_ms = host_ms;
      continue;
    }
    timing.host_samples_ms.push_back(host_ms);
    for (const auto& [stage, ms] : last->stage_ms) timing.stage_samples_ms[stage].push_back(ms);
  }
  if (warm_builds > 0)
    for (auto& [stage, ms] : last->stage_ms) ms = median(timing.stage_samples_ms[stage]);
  return {std::move(*last), std::move(timing)};
}

}  // namespace wbvh
