// Separated kernels, stage 2, in Slang: closest hits of one launch by
// persistent threads, the twin of trace/traverse_kernel.glsl (same bindings,
// push constants and specialization constants; see scheduler.slang). The
// generated stubs of every variant with Slang kernels call it, with and
// without the shader clock (CMakeLists.txt, src/params/variants.json).
__exported import scheduler;

void traverse_kernel_main<Clock : IShaderClock>(uint local_index, uint workgroup_id) {
  trace_launch_any_arity<Clock>(launch_slot(pc.sample_index, pc.bounce), workgroup_id, pc.dispatch_workgroups);
}
