// Intersection tests in Slang, the twin of trace/intersect.glsl: the lane's
// ray (RayState), the watertight ray-triangle test and the ray-box slab test,
// with the same arithmetic in the same order as GLSL, so both kernels return
// the same hits for the same rays. Used by every node layout (nodes_*.slang)
// and by the traversal loop (traversal.slang).
__exported import resources;


// Ize 2013, "Robust BVH Ray Traversal": scaling the exit distance by
// 1 + 2 * gamma(3) makes the slab test conservative under rounding.
static const float kSlabPadding = 1.0000003576f;
// Direction components below this are replaced by it (keeping the sign), so
// the reciprocal stays finite and a slab never computes 0 * inf = NaN.
static const float kTinyDirection = 1e-30f;

// --- Exact float arithmetic --------------------------------------------------
// GLSL's `precise`: the driver must not fuse (or reorder) these operations,
// so rays through an edge shared by two triangles hit at least one of them
// (watertightness) and the results match the GLSL kernel bit for bit.
// Slang 2026.12 drops both `precise` and fp-mode precise on SPIR-V (no
// NoContraction is emitted, and the optimizer may reassociate; Slang issues
// #11933 and #12198), so these emit the decorated instruction themselves.
[ForceInline]
float exact_add(float a, float b) {
  return spirv_asm {
    %r:$$float = OpFAdd $a $b;
    OpDecorate %r NoContraction;
    result:$$float = OpCopyObject %r;
  };
}
[ForceInline]
float exact_sub(float a, float b) {
  return spirv_asm {
    %r:$$float = OpFSub $a $b;
    OpDecorate %r NoContraction;
    result:$$float = OpCopyObject %r;
  };
}
[ForceInline]
float exact_mul(float a, float b) {
  return spirv_asm {
    %r:$$float = OpFMul $a $b;
    OpDecorate %r NoContraction;
    result:$$float = OpCopyObject %r;
  };
}
[ForceInline]
float3 exact_sub(float3 a, float3 b) {
  return spirv_asm {
    %r:$$float3 = OpFSub $a $b;
    OpDecorate %r NoContraction;
    result:$$float3 = OpCopyObject %r;
  };
}
[ForceInline]
float3 exact_mul(float3 a, float3 b) {
  return spirv_asm {
    %r:$$float3 = OpFMul $a $b;
    OpDecorate %r NoContraction;
    result:$$float3 = OpCopyObject %r;
  };
}
// OpDot as GLSL's precise dot(): the driver expands it in its own order, the
// same for both kernels.
[ForceInline]
float exact_dot(float3 a, float3 b) {
  return spirv_asm {
    %r:$$float = OpDot $a $b;
    OpDecorate %r NoContraction;
    result:$$float = OpCopyObject %r;
  };
}

// Normal of the triangle with edges e0 = v2 - v0, e1 = v0 - v1, e2 = v1 - v2
// whose components come from whichever of e0 x e1, e1 x e2 cancels less (as
// Embree's robust mode does): accurate for slivers, where one fixed pair of
// nearly parallel edges loses most digits.
float3 stable_normal(float3 e0, float3 e1, float3 e2) {
  const float3 p01 = exact_mul(e0.zxy, e1.yzx);
  const float3 p12 = exact_mul(e1.zxy, e2.yzx);
  const float3 n01 = exact_sub(exact_mul(e0.yzx, e1.zxy), p01);
  const float3 n12 = exact_sub(exact_mul(e1.yzx, e2.zxy), p12);
  return select(abs(p01) < abs(p12), n01, n12);
}

// --- The lane's ray -------------------------------------------------------
struct RayState {
  float3 origin, dir, inv_dir;
  float tmin;
  float closest_t;        // the ray's tmax until something is hit
  uint closest_triangle;  // kInvalidIndex: no hit (yet)
  // Watertight test (Woop, Benthin & Wald 2013): the axis of the largest
  // direction component becomes z, the others are sheared onto it.
  uint kx, ky, kz;
  float3 shear;

  __init(Ray r) {
    origin = float3(r.ox, r.oy, r.oz);
    dir = float3(r.dx, r.dy, r.dz);
    tmin = r.tmin;
    closest_t = r.tmax;
    closest_triangle = kInvalidIndex;
    const float3 tiny = select(dir < float3(0.0f), float3(-kTinyDirection), float3(kTinyDirection));
    const float3 safe = select(abs(dir) < float3(kTinyDirection), tiny, dir);
    inv_dir = 1.0f / safe;
    const float3 a = abs(dir);
    kz = a.x > a.y ? (a.x > a.z ? 0u : 2u) : (a.y > a.z ? 1u : 2u);
    kx = kz == 2u ? 0u : kz + 1u;
    ky = kx == 2u ? 0u : kx + 1u;
    if (dir[kz] < 0.0f) {  // keep the winding: swap the other two axes
      const uint k = kx;
      kx = ky;
      ky = k;
    }
    shear = float3(dir[kx] / dir[kz], dir[ky] / dir[kz], 1.0f / dir[kz]);
  }

  // Entry distance of the ray into a box, or kInfinity for a miss (or a box
  // behind the closest hit so far).
  float box_entry(float3 lo, float3 hi) {
    const float3 t0 = (lo - origin) * inv_dir;
    const float3 t1 = (hi - origin) * inv_dir;
    const float3 near = min(t0, t1), far = max(t0, t1);
    const float enter = max(max(near.x, near.y), max(near.z, tmin));
    const float leave = min(min(far.x, far.y), far.z) * kSlabPadding;
    return enter <= min(leave, closest_t) ? enter : kInfinity;
  }

  // Tests triangle `index`, keeping it when `wanted` and closer. Hit or miss
  // is decided by the watertight test (Woop, Benthin & Wald 2013: no ray
  // passes between triangles sharing an edge); the distance comes from the
  // plane of the stable normal, since the watertight test's barycentric
  // distance loses up to 1e-3 relative on needle-thin triangles. Called in
  // subgroup-uniform control flow: every lane loads (lanes with nothing to
  // test pass index 0), so the load never runs under a divergent execution
  // mask, which CPU drivers turn into a branch per lane.
  [mutating]
  void intersect(uint index, bool wanted) {
    const Triangle tri = WideBvh.triangle(index);
    const float3 a = exact_sub(float3(tri.v0x, tri.v0y, tri.v0z), origin);
    const float3 b = exact_sub(float3(tri.v1x, tri.v1y, tri.v1z), origin);
    const float3 c = exact_sub(float3(tri.v2x, tri.v2y, tri.v2z), origin);
    const float ax = exact_sub(a[kx], exact_mul(shear.x, a[kz])), ay = exact_sub(a[ky], exact_mul(shear.y, a[kz]));
    const float bx = exact_sub(b[kx], exact_mul(shear.x, b[kz])), by = exact_sub(b[ky], exact_mul(shear.y, b[kz]));
    const float cx = exact_sub(c[kx], exact_mul(shear.x, c[kz])), cy = exact_sub(c[ky], exact_mul(shear.y, c[kz]));
    // Edge functions; the same products for an edge shared by two triangles,
    // so a ray through the edge hits at least one of them.
    const float u = exact_sub(exact_mul(cx, by), exact_mul(cy, bx));
    const float v = exact_sub(exact_mul(ax, cy), exact_mul(ay, cx));
    const float w = exact_sub(exact_mul(bx, ay), exact_mul(by, ax));
    const bool outside = (u < 0.0f || v < 0.0f || w < 0.0f) && (u > 0.0f || v > 0.0f || w > 0.0f);
    const float det = exact_add(exact_add(u, v), w);
    const float3 n = stable_normal(exact_sub(c, a), exact_sub(a, b), exact_sub(b, c));
    const float t = exact_dot(a, n) / exact_dot(dir, n);
    if (wanted && !outside && det != 0.0f && t >= tmin && t < closest_t) {
      closest_t = t;
      closest_triangle = index;
    }
  }
}
