// The shared_stack variant (src/params/variants.json): traversal.glsl with the
// lane's stack in workgroup (shared) memory instead of its own, interleaved
// by lane: entry i of lane l is word i * lanes + l, so the lanes of a
// subgroup pushing or popping at the same depth touch consecutive words (one
// contiguous access where a local array is a gather per lane on CPU drivers,
// and bank-conflict free on GPUs). A common GPU design (the paper's Table 1
// lists a 4-wide kernel with 21,504 B of shared memory); the host refuses a
// stack the device's shared memory cannot hold (trace/gpu_tracer.cpp).
#ifndef WBVH_TRACE_TRAVERSAL_SHARED_STACK_GLSL
#define WBVH_TRACE_TRAVERSAL_SHARED_STACK_GLSL

#include "trace/resources.glsl"

#define WBVH_TRACE_STACK_STORAGE 1
// One array of words, exactly the stack's size for the specialization: the
// references, then (with kStackEntryNodeDistance) the entry distances as a
// second plane of the same layout, so a push or pop stays contiguous across
// the lanes in both.
const uint kSharedStackPlane = STACK_SIZE * kWorkgroupInvocations;
shared uint shared_stack_words[STACK_ENTRY == kStackEntryNodeDistance ? 2u * kSharedStackPlane : kSharedStackPlane];
uint shared_stack_slot(uint i) { return i * kWorkgroupInvocations + gl_LocalInvocationIndex; }
void stack_store_ref(uint i, uint ref) { shared_stack_words[shared_stack_slot(i)] = ref; }
uint stack_load_ref(uint i) { return shared_stack_words[shared_stack_slot(i)]; }
void stack_store_distance(uint i, float entry) {
  shared_stack_words[kSharedStackPlane + shared_stack_slot(i)] = floatBitsToUint(entry);
}
float stack_load_distance(uint i) { return uintBitsToFloat(shared_stack_words[kSharedStackPlane + shared_stack_slot(i)]); }

#include "trace/traversal.glsl"

#endif
