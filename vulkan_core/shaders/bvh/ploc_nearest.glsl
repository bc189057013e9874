// PLOC++ step 1 (bvh/README.md): the nearest neighbour of every position
// in [s, e) of the cluster list clusters[list, list + count). The walk
// starts kRadius positions early so that the first ones have all their
// backward candidates. At position t it evaluates the pairs (t, t+k),
// k = 1..kRadius, once each: as forward candidates of t and as backward
// candidates of t+k, which wait in a ring of registers until their step.
// Registers rather than shared memory: CPU drivers emulate every
// shared-memory access lane by lane. Each position gets the result of the
// reference's order (candidates by increasing position, the first taken,
// then any strictly better one), NaN areas included. The includer declares
// the buffers `clusters`, `nodes` and `nearest`.
layout(constant_id = WBVH_SPEC_PLOC_RADIUS) const uint kRadius = WBVH_DEFAULT_PLOC_RADIUS;

// Past the end of the list: the last box again (see the forward candidates).
void load_box(uint list, uint count, uint position, out vec3 lo, out vec3 hi) {
  const uint node = clusters[list + min(position, count - 1u)];
  lo = uintBitsToFloat(nodes[2u * node].xyz);
  hi = uintBitsToFloat(nodes[2u * node + 1u].xyz);
}

// The tie order of bvh/README.md (distance, then an even lower position,
// then the lower position) as one number per candidate of position t:
// 2 * distance, plus 1 for the loser of the two candidates at that distance.
uint forward_key(uint k, uint t) { return 2u * k + ((k & 1u) != 0u ? (t & 1u) : 1u); }
uint backward_key(uint d, uint t) { return 2u * d + ((d & 1u) != 0u ? ((t - d) & 1u) : 0u); }

void nearest_neighbours(uint list, uint count, uint s, uint e) {
  if (s >= e) return;
  const uint first = s > kRadius ? s - kRadius : 0u;

  // Slot k refers to position t + k: its box, and the best backward
  // candidate offered to it so far (area, distance; set by its first offer).
  vec3 ring_lo[kRadius + 1u], ring_hi[kRadius + 1u];
  float pending_area[kRadius + 1u];
  uint pending_distance[kRadius + 1u];
  for (uint k = 0u; k <= kRadius; ++k) {
    load_box(list, count, first + k, ring_lo[k], ring_hi[k]);
    pending_area[k] = 0.0;
    pending_distance[k] = 0u;
  }

  for (uint t = first; t < e; ++t) {
    // Forward candidates by decreasing offset, ties going to the closer:
    // the smallest (area, offset) but for NaN areas, which never win here.
    // Past the end of the list the ring repeats the last box, whose real
    // pair is closer and so wins every tie with its copies.
    float forward_area = 1.0 / 0.0;
    uint forward = 0u;
    bool closest_is_nan = false;
    for (uint k = kRadius; k >= 1u; --k) {
      const float area = box_area(box_min(ring_lo[0], ring_lo[k]), box_max(ring_hi[0], ring_hi[k]));
      // Position t + k: slot kRadius gets its first offer now, and so does
      // every slot at t = 0; later offers come closer, so ties go to them.
      const bool offer = k == kRadius || t == 0u || area <= pending_area[k];
      pending_area[k] = offer ? area : pending_area[k];
      pending_distance[k] = offer ? k : pending_distance[k];
      const bool take = area <= forward_area;
      forward_area = take ? area : forward_area;
      forward = take ? k : forward;
      if (k == 1u) closest_is_nan = isnan(area);
    }
    // The reference's order: the backward best came first (at position 0,
    // the closest forward one), and only a strictly better one replaces it.
    uint best;
    if (t == 0u) {
      best = closest_is_nan ? 1u : forward;
    } else {
      const uint distance = pending_distance[0];
      const float backward_area = pending_area[0];
      const bool forward_wins =
          t + 1u < count && forward != 0u &&
          (forward_area < backward_area ||
           (forward_area == backward_area && forward_key(forward, t) < backward_key(distance, t)));
      best = forward_wins ? t + forward : t - distance;
    }
    if (t >= s) nearest[t] = best;
    for (uint k = 0u; k < kRadius; ++k) {
      ring_lo[k] = ring_lo[k + 1u];
      ring_hi[k] = ring_hi[k + 1u];
      pending_area[k] = pending_area[k + 1u];
      pending_distance[k] = pending_distance[k + 1u];
    }
    load_box(list, count, t + kRadius + 1u, ring_lo[kRadius], ring_hi[kRadius]);
  }
}
