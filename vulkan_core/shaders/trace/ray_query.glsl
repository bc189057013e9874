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
#include "trace/ray_pool.glsl"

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
// dispatch in uniform control flow. Subgroups take a static batch, then
// batches from the launch's pool, as scheduler.glsl's lanes do
// (ray_pool.glsl; `workgroup` of `workgroups`, dense ids).
void trace_launch(uint slot, uint workgroup, uint workgroups) {
  const uint ray_count = slots[slot].ray_count;
  const bool pooled = pool_has_rays(ray_count, workgroups);
  const uint first_ray = ray_base(slot), first_hit = hit_base(slot);
  const uint lanes = subgroupBallotBitCount(subgroupBallot(true));
  const uint lane = subgroupBallotExclusiveBitCount(subgroupBallot(true));
  ray_pool_reset();
  launch_share_began();
  const uint started = clock_now();
  bool traced = false;
  for (uint first = static_batch(workgroup, lanes); first < ray_count;) {  // subgroup-uniform
    traced = true;
    const uint i = first + lane;
    const bool valid = i < ray_count;
    if (valid) hits[first_hit + i] = closest_hit(rays[first_ray + i]);
    const uint written = subgroupBallotBitCount(subgroupBallot(valid));
    if (subgroupElect()) atomicAdd(slots[slot].finished, written);
    if (!pooled) break;
    first = pool_batch(slot, workgroups, lanes);
  }
  launch_share_ended(slot, traced, started);
}

#endif
