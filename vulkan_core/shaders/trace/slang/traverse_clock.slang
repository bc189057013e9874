// traverse.slang with the device shader clock (VK_KHR_shader_clock), the
// twin of trace/traverse_clock.comp: devices without the clock get
// traverse.slang, whose module does not declare the capability.
// Embedded as "trace/slang/traverse_clock".
import scheduler;

[shader("compute")]
[numthreads(WORKGROUP_X, WORKGROUP_Y, 1)]
void main() { trace_launch_any_arity<DeviceClock>(launch_slot(pc.sample_index, pc.bounce)); }
