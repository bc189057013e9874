#include "bvh/cwbvh_encode.h"

#include "bvh/params.h"
#include "common/error.h"
#include "bvh/scan.h"

namespace wbvh {

CwbvhEncoder::CwbvhEncoder(const Context& context, const WideBuffers& wide, std::uint32_t capacity,
                           const CwbvhLaunch& launch)
    : context_(context), wide_(wide), launch_(launch), levels_(context, std::uint64_t(capacity) * 2 * 8, "CWBVH levels") {
  if (wide.arity != gpu::kCwbvhArity)
    throw Error("the CWBVH is 8-wide: it encodes an arity-8 tree, not arity " + std::to_string(wide.arity));
  if (!context.capabilities().shader_float64)
    throw Error(std::string(context.properties().deviceName) +
                    ": the device CWBVH encoder needs shaderFloat64 (the host encoder's double arithmetic)",
                ExitCode::kUnsupported);
  out_.capacity = capacity;
  out_.nodes.emplace(context, std::uint64_t(capacity) * 4 * gpu::kCwbvhNodeWords, "CWBVH nodes");
  out_.triangles.emplace(context, std::uint64_t(wide.triangle_count) * sizeof(gpu::Triangle), "CWBVH triangles");
  out_.triangle_ids.emplace(context, std::uint64_t(wide.triangle_count) * 4, "CWBVH triangle ids");
  out_.globals.emplace(context,
                       (WBVH_PG_LOOKBACK + std::uint64_t(launch.workgroups) * WBVH_PG_LOOKBACK_WORDS) * 4,
                       "CWBVH globals");
}

void CwbvhEncoder::record(Commands& commands, PipelineCache& pipelines, const Buffer& widen_globals,
                          std::uint32_t levels) {
  if (!cleared_) {
    commands.fill(*out_.globals, 0);
    commands.barrier();
    cleared_ = true;
  }
  const Pipeline& pipeline = pipelines.get({launch_.persistent ? "bvh/cwbvh_encode" : "bvh/cwbvh_encode_level", {},
                                            launch_.persistent ? 6u : 7u, sizeof(gpu::CwbvhEncodeParams)});
  const WideBuffers& w = wide_;
  if (launch_.persistent) {
    commands.dispatch(pipeline, {w.nodes, w.triangles, &levels_, &*out_.nodes, &*out_.triangle_ids, &*out_.globals},
                      gpu::CwbvhEncodeParams{out_.capacity, launch_.window, launch_.target, 0, 0},
                      launch_.workgroups);
  } else {
    for (std::uint32_t level = 0; level < levels; ++level) {
      commands.dispatch(pipeline,
                        {w.nodes, w.triangles, &levels_, &*out_.nodes, &*out_.triangle_ids, &*out_.globals,
                         &widen_globals},
                        gpu::CwbvhEncodeParams{out_.capacity, 0, 0, level, launch_.run}, launch_.workgroups);
      commands.barrier();
    }
  }
  commands.barrier();
  // The triangles copied in the CWBVH's order, coalesced, in a pass of their own.
  const auto g = groups_for(context_, w.triangle_count);
  commands.dispatch(pipelines.get({"bvh/cwbvh_triangles", {}, 5, sizeof(gpu::CountParams)}),
                    {&*out_.globals, w.triangles, w.triangle_ids, &*out_.triangles, &*out_.triangle_ids},
                    gpu::CountParams{w.triangle_count}, g.x, g.y);
  commands.barrier();
}

CwbvhCounts DeviceCwbvh::counts() const {
  std::array<std::uint32_t, WBVH_PG_CWBVH_STATE_WORDS> state{};
  globals->download(state.data(), sizeof(state));
  if (state[WBVH_PG_CWBVH_FAILED_NODE] != 0)
    throw Error("quantize: node " + std::to_string(~state[WBVH_PG_CWBVH_FAILED_NODE]) +
                " spans more than float range");
  const std::uint32_t parity = state[WBVH_PG_CWBVH_LEVELS] & 1u;
  if (state[WBVH_PG_CWBVH_LEVELS] == 0 || state[WBVH_PG_CWBVH_ENTRIES + parity] != 0)
    throw Error("internal: the device CWBVH encoder stopped after " + std::to_string(state[WBVH_PG_CWBVH_LEVELS]) +
                " levels with nodes left to encode");
  CwbvhCounts c;
  c.node_count = state[WBVH_PG_CWBVH_NEXT_BASE + parity];
  c.triangle_count = state[WBVH_PG_CWBVH_TRIANGLE_BASE + parity];
  if (c.node_count > capacity)
    throw Error("internal: the device CWBVH encoder made " + std::to_string(c.node_count) + " nodes for room of " +
                std::to_string(capacity));
  c.leaves_split_into_slots = state[WBVH_PG_CWBVH_SPLIT_INTO_SLOTS];
  c.leaves_split_into_nodes = state[WBVH_PG_CWBVH_SPLIT_INTO_NODES];
  for (std::uint32_t k = 0; k <= gpu::kCwbvhMaxLeafTriangles; ++k)
    c.leaf_slot_histogram[k] = state[WBVH_PG_CWBVH_HISTOGRAM + k];
  return c;
}

std::vector<std::uint32_t> DeviceCwbvh::download_nodes(std::uint32_t node_count) const {
  return nodes->download_vector<std::uint32_t>(std::size_t(node_count) * gpu::kCwbvhNodeWords);
}

}  // namespace wbvh
