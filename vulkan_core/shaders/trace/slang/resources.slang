// Resources of the Slang trace kernels: exactly the interface of
// trace/resources.glsl (descriptor set 0, the TracePush push constants, the
// same specialization constant ids), so the host builds the Slang pipeline
// from the same PipelineDesc and only swaps the shader name
// ("trace/traverse" -> "trace/slang/traverse").
//
// The data layouts come from the same header as the host's and the GLSL
// kernels' (common/layout.h, through Slang's C preprocessor).
#include "common/layout.h"

// --- Specialization constants (ids: layout.h, as in trace/resources.glsl) ---
[vk::constant_id(kSpecWorkgroupX)] const uint WORKGROUP_X = 32;
[vk::constant_id(kSpecWorkgroupY)] const uint WORKGROUP_Y = 2;
static const uint kWorkgroupInvocations = WORKGROUP_X * WORKGROUP_Y;
[vk::constant_id(kSpecArity)] const uint ARITY = 4;                      // 2, 4, 6 or 8
// The paper's Slang kernel used 96 entries (its GLSL kernel 64): the default
// when the host does not specialize it. The host passes --stack-size.
// The registry's default entries for the kernel's variant (resources.glsl).
#ifndef WBVH_STACK_SIZE_DEFAULT
#define WBVH_STACK_SIZE_DEFAULT 1
#endif
[vk::constant_id(kSpecStackSize)] const uint STACK_SIZE = WBVH_STACK_SIZE_DEFAULT;  // traversal stack entries per ray
[vk::constant_id(kSpecCounters)] const bool COUNTERS = false;            // count nodes, boxes, triangles
[vk::constant_id(kSpecFetchThreshold)] const uint FETCH_THRESHOLD = 20;  // refill a subgroup below this many busy lanes
[vk::constant_id(kSpecQuantized)] const bool QUANTIZED = false;          // nodes in the quantized layout (layout.h)
[vk::constant_id(kSpecStackEntry)] const uint STACK_ENTRY = kStackEntryNode;  // what a stack entry holds (layout.h)
[vk::constant_id(kSpecTestTraversalSpin)] const uint TEST_TRAVERSAL_SPIN = 0;  // test hook (layout.h)
[vk::constant_id(kSpecTestCountSpeculation)] const bool TEST_COUNT_SPECULATION = false;  // test hook (layout.h)

// --- Descriptor set 0 (bindings: layout.h) ----------------------------------
// The nodes and triangles bindings stay in the set layout for the host's
// single buffer list, but the kernels read the BVH through the device
// addresses in the push constants (see WideBvh below), as in GLSL.
// The paths and image bindings are used by the single kernel only. The
// single kernel hands rays, hits, paths and the image between workgroups in
// one dispatch, so there they are coherent, as in GLSL (trace/resources.glsl);
// its stubs define WBVH_SINGLE_KERNEL (CMakeLists.txt).
#ifdef WBVH_SINGLE_KERNEL
#define TRACE_COHERENT globallycoherent
#else
#define TRACE_COHERENT
#endif
[[vk::binding(kBindingRays, 0)]] TRACE_COHERENT RWStructuredBuffer<Ray> rays;
[[vk::binding(kBindingHits, 0)]] TRACE_COHERENT RWStructuredBuffer<Hit> hits;
[[vk::binding(kBindingPaths, 0)]] TRACE_COHERENT RWStructuredBuffer<PathState> paths;
[[vk::binding(kBindingImage, 0)]] TRACE_COHERENT RWStructuredBuffer<float> image;  // RGB sums per pixel
// TraceGlobals followed by one TraceSlot per launch, as 32-bit words
// (std430 layout of scalars: the same bytes as GLSL's `State` block).
// Coherent as in GLSL: the single kernel hands it between workgroups.
[[vk::binding(kBindingState, 0)]] globallycoherent RWStructuredBuffer<uint> state;

[[vk::push_constant]] ConstantBuffer<TracePush> pc;

static const float kInfinity = asfloat(0x7F800000u);

// --- Launch slots ----------------------------------------------------------
// Launch `slot` = sample * (bounces + 1) + bounce; its rays, paths and hits
// live in regions that rotate so a launch never overwrites what it reads.
uint launch_slot(uint sample_index, uint bounce) { return sample_index * (pc.bounces + 1u) + bounce; }
uint ray_base(uint slot) { return (slot % pc.ray_regions) * pc.max_rays; }
uint hit_base(uint slot) { return (slot % pc.hit_regions) * pc.max_rays; }

// --- The state buffer, word by word ---------------------------------------
// Fields are addressed by the word offsets layout.h names for TraceGlobals
// (kGlobals*Word: the word itself) and TraceSlot (kSlot*Word, through
// slot_word); C++ checks those offsets against the structs.
struct TraceState {
  // Index in `state` of field `field` (a kSlot*Word) of launch `slot`.
  static uint slot_word(uint slot, uint field) { return kTraceGlobalsWords + slot * kTraceSlotWords + field; }

  static uint load(uint word) { return state[word]; }
  static uint atomic_add(uint word, uint value) {
    uint before;
    InterlockedAdd(state[word], value, before);
    return before;
  }
  static void atomic_max(uint word, uint value) { InterlockedMax(state[word], value); }
  static uint atomic_or(uint word, uint value) {
    uint before;
    InterlockedOr(state[word], value, before);
    return before;
  }
  static void atomic_exchange(uint word, uint value) {
    uint before;
    InterlockedExchange(state[word], value, before);
  }
  static uint atomic_compare_swap(uint word, uint compare, uint value) {
    uint before;
    InterlockedCompareExchange(state[word], compare, value, before);
    return before;
  }
  // Adds to a Counter64 (lo at `word`, hi at word + 1): exact 64-bit sums
  // without 64-bit atomics, the carry out of the low word goes to the high.
  static void add_counter64(uint word, uint value) {
    const uint before = atomic_add(word, value);
    if (before + value < before) atomic_add(word + kCounter64HighWord, 1u);
  }
}

// --- The BVH, through buffer device addresses -------------------------------
// The push constants carry 64-bit addresses as two 32-bit words; a bit cast
// of the uint2 makes the pointer (OpBitcast, no Int64 capability needed), as
// GL_EXT_buffer_reference_uvec2 does in GLSL. The pointers are rebuilt from
// the push constants at every access (like GLSL's `nodes` / `triangles`
// macros) rather than kept in a variable: Slang 2026.12 leaves a Function
// variable holding a PhysicalStorageBuffer pointer without the
// AliasedPointer/RestrictPointer decoration that SPIR-V requires.
struct WideBvh {
  static Ptr<uint, Access.Read> nodes() {
    return bit_cast<Ptr<uint, Access.Read>>(uint2(pc.nodes_address_lo, pc.nodes_address_hi));
  }
  static Ptr<Triangle, Access.Read> triangles() {
    return bit_cast<Ptr<Triangle, Access.Read>>(uint2(pc.triangles_address_lo, pc.triangles_address_hi));
  }
  // Word `index` of the wide nodes (layout.h), as a uint or a float.
  static uint word(uint index) { return nodes()[index]; }
  static float float_word(uint index) { return asfloat(nodes()[index]); }
  static Triangle triangle(uint index) { return triangles()[index]; }
}
