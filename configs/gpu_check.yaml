# The prepared GPU check (tools/gpu_check.py, `make gpu-check`): the paper's staged study on
# one scene of about 1M triangles, sized to finish with the rest of the check in at most
# 8 minutes on an H100 (the study's runs are 5 methods x (2 + 2 + 2) stage values at most,
# Embree once per stage). `make gpu-check GPU_CHECK_TRIANGLES=20000 GPU_CHECK_RESOLUTION=96x96`
# runs it on lavapipe; the check rewrites the scene's triangles and the resolution into its
# own copy of this file, in its output folder.
name: gpu_check
device_type: discrete  # the check rewrites it to what its --device-type says (default discrete)
scenes:
  - {kind: interior, triangles: 1000000, seed: 1, name: bistro_int}
views: {count: 2, seed: 0}
resolution: [1920, 1080]
spp: 1
bounces: 3
repetitions: 3
timeout_s: 120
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
  Embree: {arity: 2, backend: embree}  # the CPU reference of Table 5
stages:
  - {name: ct, vary: {ct: [2, 4]}, best: average}
  - {name: workgroup, vary: {workgroup: [32x2, 32x8]}, best: minimum, using: [ct]}
  - {name: kernel, vary: {kernel: [separated, single]}, using: [ct, workgroup]}
