# The paper's study design, for a real GPU: five scenes at the paper's triangle counts
# (procedural stand-ins for bistro_int, bistro_ext, lynxsdesign, san_miguel and
# red_autumn_forest), 8 views, 15 spp, 8 bounces, 1920x1080, c_i = 2, in three stages:
# c_t 1..6 at each method's reference workgroup (32x2, 32x32 for Wide6), then the nine
# workgroup sizes at each method's best c_t (Table 2's rule), then both kernel modes at the
# best c_t and workgroup (Table 3's rule): at most 525 runs (the dry run's count, which
# README.md states) instead of the full product's 3,240 (put the three lists under sweep:
# instead of stages: for that), and one run per scene of the driver's ray queries, which
# the stages do not vary.
name: paper
scenes:
  - {kind: interior, triangles: 1040000, seed: 1, name: bistro_int}
  - {kind: street, triangles: 2830000, seed: 1, name: bistro_ext}
  - {kind: dense_room, triangles: 8200000, seed: 1, name: lynxsdesign}
  - {kind: courtyard, triangles: 9960000, seed: 1, name: san_miguel}
  - {kind: forest, triangles: 14460000, seed: 1, name: red_autumn_forest}
views: {count: 8, seed: 0}
resolution: [1920, 1080]
spp: 15
bounces: 8
repetitions: 5
timeout_s: 900
defaults:
  language: glsl
  kernel: separated
  workgroup: 32x2
  ci: 2
  stack_size: 64
  builder: ploc
methods:
  Binary: {arity: 2}
  Wide4: {arity: 4}
  Wide4 Slang: {arity: 4, language: slang, stack_size: 96}
  Wide6: {arity: 6}
  Wide8: {arity: 8}
  Wide8 CWBVH: {arity: 8, traversal: cwbvh}  # compressed 8-wide nodes, octant-ordered children (Ylitie et al. 2017)
  Ray query: {arity: 2, backend: ray_query}  # the driver's structures and ray queries (beyond the paper; arity: every method names one, the driver ignores it)
stages:
  - name: ct
    vary: {ct: [1, 2, 3, 4, 5, 6]}
    best: average
    methods: {Wide6: {workgroup: 32x32}}  # the paper's reference workgroup of the 6-ary BVH
  - name: workgroup
    vary: {workgroup: [32x2, 32x4, 32x8, 32x12, 32x16, 32x20, 32x24, 32x28, 32x32]}
    best: minimum
    using: [ct]
  - name: kernel
    vary: {kernel: [separated, single]}
    using: [ct, workgroup]
pictures: {spp: 256}
