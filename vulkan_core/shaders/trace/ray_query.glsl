// The driver's own traversal (--backend ray_query): closest hits of one
// launch by rayQueryEXT over the driver's acceleration structures
// (src/trace/ray_query_scene.cpp), in place of scheduler.glsl's
// trace_launch. The same rays in, the same hit records out, so the generate
// and shade stages are unchanged. The push constants carry the TLAS's device
// address where the other kernels get the wide nodes' (nodes_address): one
// pipeline layout for every trace kernel. The BLAS holds the mesh's
// triangles in their own order, so the primitive index is the triangle the
// shade stage reads (pc.triangles_address). The driver counts nothing, so
// COUNTERS does not apply.
#ifndef WBVH_TRACE_RAY_QUERY_GLSL
#define WBVH_TRACE_RAY_QUERY_GLSL

#extension GL_EXT_ray_query : require
#include "trace/clock.glsl"

Hit closest_hit(Ray r) {
  rayQueryEXT query;
  // Opaque geometry: the driver commits every candidate itself, so the
  // query proceeds to the closest hit in one call.
  rayQueryInitializeEXT(query, accelerationStructureEXT(packUint2x32(uvec2(pc.nodes_address_lo, pc.nodes_address_hi))),
                        gl_RayFlagsOpaqueEXT, 0xFFu, vec3(r.ox, r.oy, r.oz), r.tmin, vec3(r.dx, r.dy, r.dz), r.tmax);
  while (rayQueryProceedEXT(query)) {
  }
  if (rayQueryGetIntersectionTypeEXT(query, true) == gl_RayQueryCommittedIntersectionNoneEXT)
    return Hit(r.tmax, kInvalidIndex);
  return Hit(rayQueryGetIntersectionTEXT(query, true), uint(rayQueryGetIntersectionPrimitiveIndexEXT(query, true)));
}

// Traces every ray of launch `slot`; called by all invocations of the
// dispatch in uniform control flow. Subgroups take batches of rays from the
// launch's counter, as scheduler.glsl's lanes do, so the work needs no
// workgroup ids: the single kernel's participants are not gl_WorkGroupID.
void trace_launch(uint slot) {
  const uint ray_count = slots[slot].ray_count;
  const uint first_ray = ray_base(slot), first_hit = hit_base(slot);
  const uint lanes = subgroupBallotBitCount(subgroupBallot(true));
  const uint lane = subgroupBallotExclusiveBitCount(subgroupBallot(true));
  launch_share_began();
  const uint started = clock_now();
  bool traced = false;
  while (true) {
    uint first = 0u;
    if (subgroupElect()) first = atomicAdd(slots[slot].next_ray, lanes);
    first = subgroupBroadcastFirst(first);
    if (first >= ray_count) break;  // subgroup-uniform
    traced = true;
    const uint i = first + lane;
    const bool valid = i < ray_count;
    if (valid) hits[first_hit + i] = closest_hit(rays[first_ray + i]);
    const uint written = subgroupBallotBitCount(subgroupBallot(valid));
    if (subgroupElect()) atomicAdd(slots[slot].finished, written);
  }
  launch_share_ended(slot, traced, started);
}

#endif
