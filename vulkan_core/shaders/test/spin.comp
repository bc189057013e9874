#version 460
// Never finishes: waits for a flag nobody sets. Used to test that the host's
// fence timeout stops a hung dispatch (`wbvh selftest --hang`). The counter
// write keeps the compiler from deleting the side-effect-free loop.
layout(local_size_x = 1) in;
layout(std430, binding = 0) coherent buffer State { uint flag; uint spins; };
void main() {
  while (atomicOr(flag, 0u) == 0u) {
    atomicAdd(spins, 1u);
  }
}
