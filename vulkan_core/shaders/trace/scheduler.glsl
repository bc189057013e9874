// Ray scheduler of the traversal: persistent threads (Aila & Laine 2009)
// fetch the rays of a launch in subgroup batches and run the while-while
// traversal on them, then write the hits and the launch's counters;
// clock.glsl brackets the launch. The traversal is the variant's
// (traversal.glsl, cwbvh_traversal.glsl, ...), included before this file by
// the generated traversal_variant.glsl: start_traversal, traverse_round,
// traversal_finished and the lane's closest hit, overflow flag and counters.
// The host launches only what the device holds resident
// (trace/dispatch_size.cpp); a subgroup whose static first batch is empty
// leaves without timing, counting or touching the pool (clock.glsl,
// ray_pool.glsl).
//
// Each lane owns one ray. The loop that fetches rays is subgroup-uniform:
// the first batch is the subgroup's static one; later, when fewer than
// FETCH_THRESHOLD lanes are busy, one lane takes a batch of ray indices from
// the pool with a single atomicAdd for all idle lanes.
#ifndef WBVH_TRACE_SCHEDULER_GLSL
#define WBVH_TRACE_SCHEDULER_GLSL

#include "trace/clock.glsl"
#include "trace/ray_pool.glsl"

// Traces every ray of launch `slot`; called by all invocations of the
// dispatch in uniform control flow, in workgroup `workgroup` of
// `workgroups` (ray_pool.glsl).
void trace_launch(uint slot, uint workgroup, uint workgroups) {
  const uint ray_count = slots[slot].ray_count;
  const bool pooled = pool_has_rays(ray_count, workgroups);
  const uint first_ray = ray_base(slot), first_hit = hit_base(slot);
  const uint lanes = subgroupBallotBitCount(subgroupBallot(true));
  ray_pool_reset();
  launch_share_began();
  const uint started = clock_now();
  bool has_ray = false, traced = false, first_batch = true;
  uint ray_index = 0u;
  while (true) {
    // Refill: the static batch (every lane idle), then one atomicAdd on the
    // pool for all idle lanes of the subgroup.
    const uvec4 idle = subgroupBallot(!has_ray);
    const uint idle_count = subgroupBallotBitCount(idle);
    if (lanes - idle_count < FETCH_THRESHOLD && (first_batch || pooled)) {
      uint first = 0u;
      if (first_batch) first = static_batch(workgroup, lanes);
      else first = pool_batch(slot, workgroups, idle_count);
      first_batch = false;
      const uint candidate = first + subgroupBallotExclusiveBitCount(idle);
      const bool take = !has_ray && candidate < ray_count;
      const Ray r = rays[first_ray + (take ? candidate : 0u)];  // full-mask load, see traversal.glsl
      if (take) {
        ray_index = candidate;
        start_traversal(r);
        has_ray = true;
      }
      traced = traced || subgroupAny(take);
    }
    if (subgroupAll(!has_ray)) break;  // nothing left to fetch or trace
    traverse_round(has_ray);
    const bool done = has_ray && traversal_finished();
    if (done) {
      hits[first_hit + ray_index] = Hit(closest_t, closest_triangle);
      if (stack_overflowed) atomicAdd(globals.stack_overflows, 1u);
      has_ray = false;
    }
    const uvec4 finished = subgroupBallot(done);
    if (finished != uvec4(0u)) {
      uint nodes_sum = 0u, boxes_sum = 0u, triangles_sum = 0u;
      if (COUNTERS) {
        nodes_sum = subgroupAdd(done ? visited_nodes : 0u);
        boxes_sum = subgroupAdd(done ? tested_boxes : 0u);
        triangles_sum = subgroupAdd(done ? tested_triangles : 0u);
      }
      if (subgroupElect()) {
        atomicAdd(slots[slot].finished, subgroupBallotBitCount(finished));
        if (COUNTERS) {
          ADD_COUNTER(slots[slot].nodes_visited, nodes_sum)
          ADD_COUNTER(slots[slot].boxes_tested, boxes_sum)
          ADD_COUNTER(slots[slot].triangles_tested, triangles_sum)
        }
      }
    }
  }
  launch_share_ended(slot, traced, started);
}

#endif
