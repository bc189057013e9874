// Separated kernels, stage 2, in Slang: closest hits of one launch by
// persistent threads. The Slang twin of trace/traverse.comp (same bindings,
// push constants and specialization constants; see scheduler.slang).
// Embedded as "trace/slang/traverse".
import scheduler;

[shader("compute")]
[numthreads(WORKGROUP_X, WORKGROUP_Y, 1)]
void main() { trace_launch_any_arity<NoClock>(launch_slot(pc.sample_index, pc.bounce)); }
