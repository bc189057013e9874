# Demo sweep: the paper's five methods on the five procedural scene kinds, sized to finish
# in about 5 to 10 minutes on 2 CPU cores with lavapipe (a run: build, warm-up, 5 timed renders of 6 views).
name: demo
scenes:
  - {kind: interior, triangles: 50000, seed: 1}
  - {kind: street, triangles: 50000, seed: 1}
  - {kind: dense_room, triangles: 50000, seed: 1}
  - {kind: courtyard, triangles: 50000, seed: 1}
  - {kind: forest, triangles: 50000, seed: 1}
views: {count: 6, seed: 0}
resolution: [192, 192]
spp: 2
bounces: 4
repetitions: 5
timeout_s: 300
defaults:
  kernel: separated
  workgroup: 32x2
  ct: 2
  ci: 2
  stack_size: 64
methods:
  Binary: {arity: 2}
  Wide4: {arity: 4}
  Wide4 Slang: {arity: 4, language: slang, stack_size: 96}
  Wide6: {arity: 6}
  Wide8: {arity: 8}
