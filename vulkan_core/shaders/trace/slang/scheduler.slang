// Ray scheduler in Slang, the twin of trace/scheduler.glsl: persistent
// threads fetch the rays of a launch in subgroup batches and run the
// while-while traversal (the variant's) on them, then write the hits and
// the launch's counters; the clock type (clock.slang) brackets the launch.
//
// Each lane owns one ray. The loop that fetches rays is subgroup-uniform:
// the first batch is the subgroup's static one (ray_pool.slang); later, when
// fewer than FETCH_THRESHOLD lanes are busy, one lane takes a batch of ray
// indices from the pool with a single atomic add for all idle lanes. The ARITY
// specialization constant picks the instantiation of trace_launch when the
// pipeline is created (trace_launch_any_arity).
// The variant's traversal (traversal.slang, ...): generated in the variant's
// own search path (CMakeLists.txt, src/params/variants.json).
__exported import traversal_variant;
__exported import clock;
__exported import ray_pool;

// Traces every ray of launch `slot`; called by all invocations of the
// dispatch in uniform control flow, in workgroup `workgroup` of
// `workgroups` (ray_pool.slang).
void trace_launch<Node : IWideNode, Clock : IShaderClock>(uint slot, uint workgroup, uint workgroups) {
  const uint ray_count = TraceState.load(TraceState.slot_word(slot, kSlotRayCountWord));
  const bool pooled = pool_has_rays(ray_count, workgroups);
  const uint first_ray = ray_base(slot), first_hit = hit_base(slot);
  const uint lanes = WaveActiveCountBits(true);
  ray_pool_reset();
  launch_share_began();
  const uint started = Clock.now();
  Traversal<Node> lane = Traversal<Node>();
  bool has_ray = false, traced = false, first_batch = true;
  uint ray_index = 0u;
  while (true) {
    // Refill: the static batch (every lane idle), then one atomic add on the
    // pool for all idle lanes of the subgroup.
    const uint idle_count = WaveActiveCountBits(!has_ray);
    if (lanes - idle_count < FETCH_THRESHOLD && (first_batch || pooled)) {
      uint first = 0u;
      if (first_batch) first = static_batch(workgroup, lanes);
      else first = pool_batch(slot, workgroups, idle_count);
      first_batch = false;
      const uint candidate = first + WavePrefixCountBits(!has_ray);
      const bool take = !has_ray && candidate < ray_count;
      const Ray r = rays[first_ray + (take ? candidate : 0u)];
      if (take) {
        ray_index = candidate;
        lane.start(r);
        has_ray = true;
      }
      traced = traced || WaveActiveAnyTrue(take);
    }
    if (WaveActiveAllTrue(!has_ray)) break;  // nothing left to fetch or trace
    lane.round(has_ray);
    const bool done = has_ray && lane.finished();
    if (done) {
      hits[first_hit + ray_index] = { lane.ray.closest_t, lane.ray.closest_triangle };
      if (lane.stack.overflowed) TraceState.atomic_add(kGlobalsStackOverflowsWord, 1u);
      has_ray = false;
    }
    const uint finished_count = WaveActiveCountBits(done);
    if (finished_count != 0u) {
      uint nodes_sum = 0u, boxes_sum = 0u, triangles_sum = 0u;
      if (COUNTERS) {
        nodes_sum = WaveActiveSum(done ? lane.visited_nodes : 0u);
        boxes_sum = WaveActiveSum(done ? lane.tested_boxes : 0u);
        triangles_sum = WaveActiveSum(done ? lane.tested_triangles : 0u);
      }
      if (WaveIsFirstLane()) {
        TraceState.atomic_add(TraceState.slot_word(slot, kSlotFinishedWord), finished_count);
        if (COUNTERS) {
          TraceState.add_counter64(TraceState.slot_word(slot, kSlotNodesVisitedWord), nodes_sum);
          TraceState.add_counter64(TraceState.slot_word(slot, kSlotBoxesTestedWord), boxes_sum);
          TraceState.add_counter64(TraceState.slot_word(slot, kSlotTrianglesTestedWord), triangles_sum);
        }
      }
    }
  }
  launch_share_ended<Clock>(slot, traced, started);
}

// The ARITY specialization constant selects the instantiation; the driver
// folds the switch when it specializes the pipeline. Other arities trace
// nothing (the host accepts only 2, 4, 6 and 8).
void trace_launch_any_arity<Clock : IShaderClock>(uint slot, uint workgroup, uint workgroups) {
  switch (ARITY) {
    case 2: trace_launch<WideNode2, Clock>(slot, workgroup, workgroups); break;
    case 4: trace_launch<WideNode4, Clock>(slot, workgroup, workgroups); break;
    case 6: trace_launch<WideNode6, Clock>(slot, workgroup, workgroups); break;
    case 8: trace_launch<WideNode8, Clock>(slot, workgroup, workgroups); break;
    default: break;
  }
}
