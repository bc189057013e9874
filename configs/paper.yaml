# The paper's full measurement grid, for a real GPU: five scenes at the paper's triangle
# counts (procedural stand-ins for bistro_int, bistro_ext, lynxsdesign, san_miguel and
# red_autumn_forest), 8 views, 15 spp, 8 bounces, 1920x1080; c_t 1..6, workgroups
# 32x2..32x32 and both kernel modes for every method (c_i = 2 as in the paper).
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
  ci: 2
  stack_size: 64
  builder: ploc
methods:
  Binary: {arity: 2}
  Wide4: {arity: 4}
  Wide4 Slang: {arity: 4, language: slang, stack_size: 96}
  Wide6: {arity: 6}
  Wide8: {arity: 8}
sweep:
  ct: [1, 2, 3, 4, 5, 6]
  workgroup: [32x2, 32x4, 32x8, 32x12, 32x16, 32x20, 32x24, 32x28, 32x32]
  kernel: [separated, single]
