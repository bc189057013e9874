# CI smoke sweep: every GLSL arity (and the quantized 4-wide nodes, the CWBVH and the driver's ray queries) on two small scenes, on lavapipe in well under 5 minutes.
name: ci
scenes:
  - {kind: interior, triangles: 10000, seed: 1}
  - {kind: forest, triangles: 10000, seed: 1}
views: {count: 2, seed: 0}
resolution: [128, 128]
spp: 1
bounces: 2
repetitions: 5
timeout_s: 120
verify: true  # every run also checked against Embree (wbvh verify)
defaults:
  language: glsl
  kernel: separated
  workgroup: 32x2
methods:
  Binary: {arity: 2}
  Wide4: {arity: 4}
  Wide4 quantized: {arity: 4, nodes: quantized}  # 8-bit child boxes (beyond the paper)
  Wide6: {arity: 6}
  Wide8: {arity: 8}
  Wide8 CWBVH: {arity: 8, traversal: cwbvh}  # compressed 8-wide nodes, octant-ordered children (Ylitie et al. 2017)
  Ray query: {arity: 2, backend: ray_query}  # the driver's structures and ray queries (beyond the paper; arity: every method names one, the driver ignores it)
