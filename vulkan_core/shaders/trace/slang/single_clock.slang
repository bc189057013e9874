// single.slang with the device shader clock (VK_KHR_shader_clock), twin of
// trace/single_clock.comp. Embedded as "trace/slang/single_clock".
import single_kernel;

[shader("compute")]
[numthreads(WORKGROUP_X, WORKGROUP_Y, 1)]
void main(uint local_index: SV_GroupIndex) {
  run_single_kernel<DeviceClock>(local_index);
}
