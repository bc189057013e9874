#include "bvh/device_build.h"

#include <algorithm>
#include <array>
#include <bit>
#include <chrono>
#include <cstring>
#include <utility>

#include "bvh/params.h"
#include "bvh/radix_sort.h"
#include "bvh/scan.h"
#include "common/error.h"
#include "common/statistics.h"
#include "device/commands.h"
#include "device/timestamps.h"
#include "device/dispatch_size.h"

namespace wbvh {
namespace {

using gpu::uint;

float from_ordered_bits(std::uint32_t u) {
  const std::uint32_t bits = (u & 0x80000000u) ? (u & 0x7FFFFFFFu) : ~u;
  float f;
  std::memcpy(&f, &bits, 4);
  return f;
}

// Device time of each stage: timestamps between the stages of a submission
// (mark() closes the interval since the previous one), added per stage at
// the submission's end. The dispatches recorded since the previous mark go
// to its stage; the fence wait and readbacks that follow a submission go to
// its last stage, or to the one account() names.
class StageTimer {
 public:
  static constexpr std::uint32_t kMaxMarks = 15;
  StageTimer(const Context& context, DeviceBuildResult& result)
      : context_(context), timestamps_(context, kMaxMarks + 1), result_(result), mark_(context.activity()) {}
  void begin(Commands& commands) {
    timestamps_.reset(commands);
    timestamps_.write(commands, 0);
    stages_.clear();
  }
  void mark(Commands& commands, const std::string& stage) {
    if (stages_.size() == kMaxMarks) throw Error("internal: too many build stages in one submission");
    stages_.push_back(stage);
    timestamps_.write(commands, static_cast<std::uint32_t>(stages_.size()));
    account(stage);
  }
  // The fence wait goes to `wait_stage` (the last stage's by default).
  void submit(Commands& commands, const std::string& label, const std::string& wait_stage = {}) {
    // The pool is read whole: the unused queries get the last time too.
    for (auto k = static_cast<std::uint32_t>(stages_.size()) + 1; k <= kMaxMarks; ++k) timestamps_.write(commands, k);
    commands.submit_and_wait(label);
    const auto ticks = timestamps_.read();
    for (std::uint32_t k = 0; k < stages_.size(); ++k)
      result_.stage_ms[stages_[k]] += timestamps_.elapsed_ms(ticks, k, k + 1);
    account(wait_stage.empty() ? stages_.back() : wait_stage);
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
  std::vector<std::string> stages_;
};

struct Pipelines {
  explicit Pipelines(PipelineCache& cache) : cache(cache) {}
  template <class Params>
  const Pipeline& get(const char* shader, std::uint32_t buffers) {
    return cache.get({shader, {}, buffers, sizeof(Params)});
  }
  PipelineCache& cache;
};

// A persistent kernel's launch (bvh/persistent.glsl): as the single trace
// kernel's, more workgroups than run at once, occupancy discovery admitting
// those that do; `fallback` workgroups where the device reports no compute
// units.
constexpr std::uint32_t kCpuBuildDiscoveryWindow = 1u << 20;
struct PersistentLaunch {
  std::uint32_t workgroups, window, target;
};
PersistentLaunch persistent_launch(const Context& context, std::uint32_t fallback) {
  const DispatchSize size = single_kernel_workgroups(context, 0, WBVH_STRIPE_WORKGROUP, std::max(1u, fallback));
  // A build kernel runs for a whole stage, so waiting longer for a CPU
  // driver's slow thread to arrive pays: the poll still closes as soon as
  // every driver thread is in (the target).
  const bool cpu = context.properties().deviceType == VK_PHYSICAL_DEVICE_TYPE_CPU;
  return {size.workgroups, cpu ? std::max(size.discovery->window, kCpuBuildDiscoveryWindow) : size.discovery->window,
          size.discovery->target};
}
// Globals of a persistent or indirect kernel with at most `workgroups`
// look-back slots (params.h).
std::uint64_t globals_bytes(std::uint32_t workgroups) {
  return (WBVH_PG_LOOKBACK + std::uint64_t(workgroups) * WBVH_PG_LOOKBACK_WORDS) * 4;
}

// Each build kernel has one specialization constant, id 0: the one-value
// lists below.
static_assert(WBVH_SPEC_PLOC_RADIUS == 0 && WBVH_SPEC_WIDEN_ARITY == 0);

// Iterations (levels) recorded per submission by the recorded loops: real
// meshes take 48-70 PLOC++ iterations and 12-20 levels, so one batch
// usually suffices; the host checks and records more where not.
constexpr std::uint32_t kPlocBatch = 96;
constexpr std::uint32_t kWidenBatch = 32;
// Workgroups per CPU driver thread in the recorded loops' dispatches.
constexpr std::uint32_t kCpuGroupsPerThread = 8;
// Walks per lane of the treelet restructuring on CPU drivers.
constexpr std::uint32_t kTreeletCpuStripe = 64;

}  // namespace

std::string to_string(DeviceLoop loop) {
  switch (loop) {
    case DeviceLoop::kAuto: return "auto";
    case DeviceLoop::kPersistent: return "persistent";
    case DeviceLoop::kRecorded: return "recorded";
  }
  return "?";
}

DeviceLoop device_loop_from_string(const std::string& name) {
  for (DeviceLoop loop : {DeviceLoop::kAuto, DeviceLoop::kPersistent, DeviceLoop::kRecorded})
    if (to_string(loop) == name) return loop;
  throw Error("unknown device loop '" + name + "' (auto, persistent or recorded)");
}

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
  const bool cpu_driver = context.properties().deviceType == VK_PHYSICAL_DEVICE_TYPE_CPU;
  result.loop = options.loop != DeviceLoop::kAuto ? options.loop
                : cpu_driver                     ? DeviceLoop::kRecorded
                                                 : DeviceLoop::kPersistent;
  const bool persistent = result.loop == DeviceLoop::kPersistent;
  Pipelines pipelines(cache);
  Commands commands(context);
  StageTimer timer(context, result);
  auto groups = [&](std::uint64_t invocations) { return groups_for(context, invocations); };

  RadixSort sort(context, cache, n, options.radix_shape);
  result.radix_shape = sort.shape();
  Buffer triangles(context, std::uint64_t(n) * sizeof(gpu::Triangle), "triangles");
  triangles.upload(input);

  // The binary BVH in one submission, from the triangles to the leaf
  // collapse: the host waits once, for the openable count that sizes the
  // wide nodes.
  // 1. Boxes and centroid bounds.
  Buffer boxes(context, std::uint64_t(n) * sizeof(gpu::Aabb), "triangle boxes");
  Buffer bounds(context, WBVH_BOUNDS_WORDS * 4, "centroid bounds");
  timer.begin(commands);
  commands.fill(bounds, 0);
  commands.barrier();
  auto g = groups(n);
  commands.dispatch(pipelines.get<gpu::CountParams>("bvh/triangle_bounds", 3), {&triangles, &boxes, &bounds},
                    gpu::CountParams{n}, g.x, g.y);
  commands.barrier();
  timer.mark(commands, "bounds");

  // 2. Morton codes (the scale is computed on the device, checked below).
  commands.dispatch(cache.get({"bvh/morton_scale", {}, 1, 0}), {&bounds}, 1);
  commands.barrier();
  Buffer codes_a(context, std::uint64_t(n) * 4, "morton codes"), codes_b(context, std::uint64_t(n) * 4, "sorted codes");
  Buffer order_a(context, std::uint64_t(n) * 4, "order"), order_b(context, std::uint64_t(n) * 4, "order (scratch)");
  commands.dispatch(pipelines.get<gpu::MortonParams>("bvh/morton", 4), {&boxes, &codes_a, &order_a, &bounds},
                    gpu::MortonParams{n}, g.x, g.y);
  commands.barrier();
  timer.mark(commands, "morton");

  // 3. Stable radix sort of (code, index), ending back in the *_a buffers.
  // Unsorted codes are kept for the tests.
  std::optional<Buffer> unsorted;
  if (options.keep_intermediates) {
    unsorted.emplace(context, std::uint64_t(n) * 4, "unsorted morton codes");
    commands.copy(codes_a, *unsorted, std::uint64_t(n) * 4);
  }
  sort.record(commands, codes_a, order_a, codes_b, order_b, n);
  commands.barrier();
  timer.mark(commands, "sort");

  // 4. Binary BVH and its leaf collapse (bvh/README.md, step 4): PLOC++
  // computes the collapse as it creates the nodes (children first), the
  // LBVH bottom-up in a pass of its own.
  Buffer nodes(context, std::uint64_t(node_total) * sizeof(gpu::BinaryNode), "binary nodes");
  Buffer collapse(context, std::uint64_t(node_total) * 8, "leaf-collapse values");
  Buffer clusters(context, std::uint64_t(n) * 2 * 4, "clusters");  // PLOC++: two lists
  const std::string builder_stage = to_string(config.builder);
  commands.dispatch(pipelines.get<gpu::LeafParams>("bvh/leaves", 5),
                    {&boxes, &order_a, &nodes, &collapse, &clusters}, gpu::LeafParams{n, config.ci}, g.x, g.y);
  commands.barrier();
  uint root = 0;
  // Where the openable count lands: the LBVH's collapse pass counts in a
  // word of its own, PLOC++ in its globals.
  Buffer counters(context, 4, "openable count");
  std::optional<Buffer> ploc_globals;
  std::array<std::uint32_t, WBVH_PG_PLOC_COUNT + 2> ploc_state{};  // its state words, read after the build
  commands.fill(counters, 0);
  // PLOC++'s treelet restructuring, recorded behind its iterations (in each
  // batch: it does nothing until the list has one cluster left).
  std::optional<Buffer> treelet_parents, treelet_visits, treelet_starts;
  auto record_treelets = [&] {
    if (!treelet_visits) return;
    // A stripe of walks per lane on CPU drivers, which pay for every
    // workgroup launched; one on GPUs.
    const std::uint32_t stripe = cpu_driver ? kTreeletCpuStripe : 1;
    const gpu::TreeletParams params{n, node_total - 1, config.ct, config.ci, config.max_leaf_size,
                                    config.treelet_leaves, config.treelet_min_triangles, stripe};
    const auto gi = groups(n - 1);
    // A workgroup per subgroup, whose lanes share each treelet's work through
    // shared memory. A CPU driver runs a subgroup as one SIMD instruction
    // stream, lanes in lockstep, so the lanes' writes are ordered by the
    // memory barriers alone; its execution barrier suspends a coroutine and
    // made the restructuring 2-3x slower on lavapipe.
    const std::uint32_t treelet_workgroup = std::min(context.capabilities().subgroup_size, WBVH_TREELET_MAX_WORKGROUP);
    const std::uint32_t lanes_in_lockstep = cpu_driver && !options.treelet_barriers ? 1 : 0;
    const auto gt = groups_for(context, (n + stripe - 1) / stripe, treelet_workgroup);  // at most n starts
    commands.fill(*treelet_visits, 0);
    commands.fill(*treelet_starts, 0);
    commands.barrier();
    commands.dispatch(pipelines.get<gpu::TreeletParams>("bvh/treelet_parents", 5),
                      {&nodes, &*treelet_parents, &*ploc_globals, &collapse, &*treelet_starts}, params, gi.x, gi.y);
    commands.barrier();
    commands.dispatch(cache.get({"bvh/treelet", {treelet_workgroup, lanes_in_lockstep}, 6, sizeof(gpu::TreeletParams)}),
                      {&nodes, &*treelet_parents, &*treelet_visits, &collapse, &*ploc_globals, &*treelet_starts},
                      params, gt.x, gt.y);
    commands.barrier();
  };
  if (n > 1 && config.builder == Builder::kPloc && config.treelet_leaves >= 3) {
    treelet_parents.emplace(context, std::uint64_t(node_total) * 4, "treelet parents");
    treelet_visits.emplace(context, std::uint64_t(n - 1) * 4, "treelet visit counters");
    treelet_starts.emplace(context, (std::uint64_t(n) + 1) * 4, "treelet walk starts");  // count, at most n nodes
  }
  if (n > 1 && config.builder == Builder::kLbvh) {
    Buffer parents(context, std::uint64_t(node_total) * 4, "parents");
    Buffer visits(context, std::uint64_t(n) * 4, "visit counters");
    commands.fill(visits, 0);
    const auto gi = groups(n - 1);
    commands.dispatch(pipelines.get<gpu::CountParams>("bvh/lbvh", 3), {&codes_a, &nodes, &parents},
                      gpu::CountParams{n}, gi.x, gi.y);
    commands.barrier();
    root = n;
    timer.mark(commands, builder_stage);
    commands.dispatch(pipelines.get<gpu::CollapseParams>("bvh/collapse", 5),
                      {&nodes, &parents, &visits, &collapse, &counters},
                      gpu::CollapseParams{n, root, config.ct, config.ci, config.max_leaf_size}, g.x, g.y);
    commands.barrier();
    timer.mark(commands, "collapse");
    timer.submit(commands, "bvh/lbvh");
  } else if (n > 1 && persistent) {
    const PersistentLaunch launch =
        persistent_launch(context, (n + WBVH_STRIPE_WORKGROUP * config.ploc_radius - 1) /
                                       (WBVH_STRIPE_WORKGROUP * config.ploc_radius));
    ploc_globals.emplace(context, globals_bytes(launch.workgroups), "PLOC++ globals");
    result.persistent["ploc"].workgroups = launch.workgroups;
    Buffer nearest(context, std::uint64_t(n) * 4, "nearest neighbours");
    commands.fill(*ploc_globals, 0);
    commands.barrier();
    commands.dispatch(cache.get({"bvh/ploc", {config.ploc_radius}, 5, sizeof(gpu::PlocParams)}),
                      {&clusters, &nodes, &collapse, &nearest, &*ploc_globals},
                      gpu::PlocParams{n, launch.window, launch.target, config.ct, config.ci, config.max_leaf_size, 0, 0, 0},
                      launch.workgroups);
    commands.barrier();
    record_treelets();
    root = node_total - 1;
    timer.mark(commands, builder_stage);
    timer.submit(commands, "bvh/ploc");
    result.stage_ms.try_emplace("collapse", 0.0);  // inside the PLOC++ stage
  } else if (n > 1) {
    // Stripes of consecutive positions per lane: on CPU drivers, whose lanes
    // run in order anyway and which pay for every workgroup launched (every
    // iteration launches the first one's count), long enough for
    // kCpuGroupsPerThread workgroups per driver thread; short ones give a
    // GPU enough invocations. At most 65535 workgroups (X only: the tickets
    // count them).
    const uint max_groups = cpu_driver ? kCpuGroupsPerThread * concurrent_cpu_workgroups()
                                       : std::min(65535u, context.properties().limits.maxComputeWorkGroupCount[0]);
    uint stripe = std::max(config.ploc_radius, cpu_driver ? 128u : 16u);
    stripe = std::max<uint>(stripe, static_cast<uint>((std::uint64_t(n) + std::uint64_t(max_groups) *
                                                          WBVH_STRIPE_WORKGROUP - 1) /
                                                         (std::uint64_t(max_groups) * WBVH_STRIPE_WORKGROUP)));
    const uint first_groups = ((n + stripe - 1) / stripe + WBVH_STRIPE_WORKGROUP - 1) / WBVH_STRIPE_WORKGROUP;
    ploc_globals.emplace(context, globals_bytes(first_groups), "PLOC++ globals");
    Buffer nearest(context, std::uint64_t(n) * 4, "nearest neighbours");
    const Pipeline& iteration_pipeline =
        cache.get({"bvh/ploc_iteration", {config.ploc_radius}, 5, sizeof(gpu::PlocParams)});
    commands.fill(*ploc_globals, 0);
    commands.barrier();
    uint iteration = 0;
    for (uint batch = 0;; ++batch) {
      if (batch > 0) timer.begin(commands);
      const uint batch_size = options.batch_iterations > 0 ? options.batch_iterations : kPlocBatch;
      for (uint end = iteration + batch_size; iteration < end; ++iteration) {
        for (uint phase = 0; phase < 2; ++phase) {
          const gpu::PlocParams params{n, 0, 0, config.ct, config.ci, config.max_leaf_size, iteration, stripe, phase};
          commands.dispatch(iteration_pipeline, {&clusters, &nodes, &collapse, &nearest, &*ploc_globals}, params,
                            first_groups);
          commands.barrier();
        }
      }
      record_treelets();
      timer.mark(commands, builder_stage);
      timer.submit(commands, "bvh/ploc iterations up to " + std::to_string(iteration - 1));
      ploc_globals->download(ploc_state.data(), sizeof(ploc_state));
      // The count the last iteration run left (the later ones did nothing).
      if (ploc_state[WBVH_PG_PLOC_COUNT + (ploc_state[WBVH_PG_PLOC_ITERATIONS] & 1u)] <= 1) break;
      timer.account(builder_stage);
    }
    root = node_total - 1;
    result.stage_ms.try_emplace("collapse", 0.0);  // inside the PLOC++ stage
  } else {
    timer.mark(commands, builder_stage);
    timer.submit(commands, "bvh/leaves");
    result.stage_ms.try_emplace("collapse", 0.0);
  }
  uint openable = 0;
  if (ploc_globals) {
    if (persistent) ploc_globals->download(ploc_state.data(), sizeof(ploc_state));
    result.ploc_iterations = ploc_state[WBVH_PG_PLOC_ITERATIONS];
    openable = ploc_state[WBVH_PG_PLOC_OPENABLE];
    if (persistent) result.persistent["ploc"].discovered = ploc_state[WBVH_PG_DISCOVERED];
  } else {
    counters.download(&openable, 4);
  }
  timer.account(builder_stage);
  if (options.keep_intermediates) {
    const auto b = bounds.download_vector<std::uint32_t>(6);
    result.morton = MortonResult{{from_ordered_bits(~b[0]), from_ordered_bits(~b[1]), from_ordered_bits(~b[2]),
                                  from_ordered_bits(b[3]), from_ordered_bits(b[4]), from_ordered_bits(b[5])},
                                 unsorted->download_vector<std::uint32_t>(n)};
    result.sort = SortResult{order_a.download_vector<std::uint32_t>(n)};
    result.binary = BinaryBvh{nodes.download_vector<gpu::BinaryNode>(node_total), root, n, result.ploc_iterations};
    CollapseResult& c = result.collapse.emplace();
    for (const auto& [cost_bits, count] : collapse.download_vector<std::array<std::uint32_t, 2>>(node_total)) {
      c.collapsible.push_back((count & WBVH_COLLAPSIBLE) != 0 ? 1 : 0);
      c.prim_count.push_back(count & ~WBVH_COLLAPSIBLE);
      c.cost.push_back(std::bit_cast<float>(cost_bits));
    }
    timer.skip();
  }

  // 5. Wide conversion and layout in one persistent dispatch, then the
  // triangles, in one submission.
  const uint capacity = openable + 1;  // every wide node but the root is an openable binary node
  DeviceBvh& bvh = result.bvh;
  bvh.arity = arity;
  bvh.triangle_count = n;
  bvh.nodes.emplace(context, std::uint64_t(capacity) * gpu::wide_node_bytes(arity), "wide nodes");
  bvh.triangles.emplace(context, std::uint64_t(n) * sizeof(gpu::Triangle), "reordered triangles");
  bvh.triangle_ids.emplace(context, std::uint64_t(n) * 4, "triangle ids");
  Buffer levels(context, std::uint64_t(capacity) * 2 * 8, "widen levels");
  Buffer children(context, std::uint64_t(capacity) * arity * 8, "wide children");
  Buffer leaf_roots(context, std::uint64_t(n) * 4, "leaf roots");
  const Pipeline& widen_pipeline = cache.get({persistent ? "bvh/widen" : "bvh/widen_level", {arity}, 7,
                                              sizeof(gpu::WidenParams)});
  // Recorded: runs of entries per lane, long on CPU drivers (as the PLOC++
  // stripes), at most 65535 workgroups.
  const uint max_widen_groups = cpu_driver ? kCpuGroupsPerThread * concurrent_cpu_workgroups() : 65535u;
  const uint run = std::max(cpu_driver ? 32u : 1u, (capacity + max_widen_groups * WBVH_STRIPE_WORKGROUP - 1) /
                                                       (max_widen_groups * WBVH_STRIPE_WORKGROUP));
  const PersistentLaunch launch =
      persistent ? persistent_launch(context, (capacity + WBVH_STRIPE_WORKGROUP - 1) / WBVH_STRIPE_WORKGROUP)
                 : PersistentLaunch{((capacity + run - 1) / run + WBVH_STRIPE_WORKGROUP - 1) / WBVH_STRIPE_WORKGROUP,
                                    0, 0};
  Buffer widen_globals(context, globals_bytes(launch.workgroups), "widen globals");
  if (persistent) result.persistent["widen"].workgroups = launch.workgroups;
  // The CWBVH: every wide node and every leaf of more than 3 triangles
  // (which may become a node of its own) at most; its levels run as the
  // wide conversion's.
  std::optional<CwbvhEncoder> encoder;
  if (options.encode_cwbvh) {
    const uint cwbvh_capacity = capacity + n / (gpu::kCwbvhMaxLeafTriangles + 1);
    // Recorded: runs of at least 32 entries per lane on CPU drivers, each
    // level spread over every workgroup launched (cwbvh_encode_level.comp).
    const uint min_run = cpu_driver ? 32u : 1u;
    CwbvhLaunch encode_launch{persistent, 0, 0, 0, min_run};
    if (persistent) {
      const PersistentLaunch p =
          persistent_launch(context, (cwbvh_capacity + WBVH_STRIPE_WORKGROUP - 1) / WBVH_STRIPE_WORKGROUP);
      encode_launch = {true, p.workgroups, p.window, p.target, 0};
    } else {
      encode_launch.workgroups = std::min(
          max_widen_groups, ((cwbvh_capacity + min_run - 1) / min_run + WBVH_STRIPE_WORKGROUP - 1) / WBVH_STRIPE_WORKGROUP);
    }
    encoder.emplace(context, WideBuffers{arity, n, &*bvh.nodes, &*bvh.triangles, &*bvh.triangle_ids}, cwbvh_capacity,
                    encode_launch);
  }
  timer.begin(commands);
  commands.fill(leaf_roots, gpu::kInvalidIndex);
  commands.fill(widen_globals, 0);
  commands.barrier();
  std::array<std::uint32_t, WBVH_PG_WIDEN_TRIANGLE_BASE + 2> state{};  // the globals' state words
  std::initializer_list<const Buffer*> widen_buffers = {&nodes,      &collapse,  &levels,        &children,
                                                        &*bvh.nodes, &leaf_roots, &widen_globals};
  // The reordered triangles follow in the same submission; where a batch
  // of levels did not finish, they are made again after the next one.
  // The mark before them also works around a hang on lavapipe (Mesa 25.0):
  // after the recorded levels, leaf_triangles.comp read stale leaf roots
  // despite the barrier; a timestamp between them makes it wait. Then the
  // CWBVH, whose levels are at most the wide tree's plus one (a leaf node's
  // children are leaves): those recorded after a batch that did not finish
  // the conversion do nothing. The submission's fence wait stays the
  // conversion's.
  auto record_leaf_triangles = [&](uint wide_levels_recorded) {
    timer.mark(commands, "widen");
    commands.dispatch(pipelines.get<gpu::CountParams>("bvh/leaf_triangles", 6),
                      {&leaf_roots, &nodes, &collapse, &triangles, &*bvh.triangles, &*bvh.triangle_ids},
                      gpu::CountParams{n}, g.x, g.y);
    timer.mark(commands, "widen");
    if (encoder) {
      commands.barrier();
      encoder->record(commands, cache, widen_globals, wide_levels_recorded + 1);
      timer.mark(commands, "cwbvh_encode");
    }
  };
  if (persistent) {
    commands.dispatch(widen_pipeline, widen_buffers,
                      gpu::WidenParams{n, root, capacity, launch.window, launch.target, 0, 0}, launch.workgroups);
    commands.barrier();
    record_leaf_triangles(0);
    timer.submit(commands, "bvh/widen", "widen");
  } else {
    const uint batch_size = options.batch_levels > 0 ? options.batch_levels : kWidenBatch;
    for (uint level = 0;; level += batch_size) {
      for (uint l = level; l < level + batch_size; ++l) {
        const gpu::WidenParams params{n, root, capacity, 0, 0, l, run};
        commands.dispatch(widen_pipeline, widen_buffers, params, launch.workgroups);
        commands.barrier();
      }
      record_leaf_triangles(level + batch_size);
      timer.submit(commands, "bvh/widen levels " + std::to_string(level) + "-" + std::to_string(level + batch_size - 1),
                   "widen");
      widen_globals.download(state.data(), sizeof(state));
      if (state[WBVH_PG_WIDEN_ENTRIES + (state[WBVH_PG_WIDEN_LEVELS] & 1u)] == 0) break;
      timer.account("widen");
      timer.begin(commands);
    }
  }

  if (persistent) widen_globals.download(state.data(), sizeof(state));
  std::array<std::uint32_t, WBVH_BOUNDS_WORDS> b{};
  bounds.download(b.data(), sizeof(b));
  timer.account("widen");
  result.widen_levels = state[WBVH_PG_WIDEN_LEVELS];
  if (persistent) result.persistent["widen"].discovered = state[WBVH_PG_DISCOVERED];
  const uint parity = result.widen_levels & 1u;
  bvh.node_count = state[WBVH_PG_WIDEN_NEXT_BASE + parity];
  const uint placed = state[WBVH_PG_WIDEN_TRIANGLE_BASE + parity];
  if (bvh.node_count > capacity)
    throw Error("internal: wide conversion made more nodes than openable binary nodes");
  if (placed != n)
    throw Error("internal: wide leaves hold " + std::to_string(placed) + " of " + std::to_string(n) + " triangles");
  if (encoder) result.cwbvh.emplace(encoder->take());
  // The device's Morton scale must be the correctly rounded one the CPU
  // reference computes (bvh/README.md, step 1).
  float extent = 0.0f;
  for (int a = 0; a < 3; ++a) extent = std::max(extent, from_ordered_bits(b[3 + a]) - from_ordered_bits(~b[a]));
  const float scale = extent > 0.0f ? 1024.0f / extent : 0.0f;
  for (int a = 0; a < 3; ++a) {
    if (std::bit_cast<std::uint32_t>(scale) != b[6 + a])
      throw Error("the device computed the Morton scale " + std::to_string(std::bit_cast<float>(b[6 + a])) +
                  " where 1024 / extent rounds to " + std::to_string(scale) + " (axis " + std::to_string(a) +
                  "): its division is not correctly rounded");
  }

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
                       const BuildConfig& config, std::uint32_t warm_builds, bool keep_intermediates,
                       DeviceLoop loop, RadixShape radix_shape, bool encode_cwbvh) {
  BuildTiming timing;
  std::optional<DeviceBuildResult> last;
  for (std::uint32_t b = 0; b <= warm_builds; ++b) {
    last.reset();  // its buffers go before the next build's
    const auto start = std::chrono::steady_clock::now();
    last.emplace(build_on_device(context, pipelines, triangles, config,
                                 {.keep_intermediates = keep_intermediates && b == warm_builds,
                                  .loop = loop,
                                  .radix_shape = radix_shape,
                                  .encode_cwbvh = encode_cwbvh}));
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
