// The Slang single kernel (single_kernel.slang), twin of trace/single.comp.
// Embedded as "trace/slang/single".
import single_kernel;

[shader("compute")]
[numthreads(WORKGROUP_X, WORKGROUP_Y, 1)]
void main(uint local_index: SV_GroupIndex) {
  run_single_kernel<NoClock>(local_index);
}
