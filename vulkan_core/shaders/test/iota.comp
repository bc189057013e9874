#version 460
// values[i] = i * multiplier: the smallest end-to-end check of the device
// layer (spec constant workgroup size, push constants, a storage buffer).
layout(local_size_x_id = 0) in;
layout(std430, binding = 0) writeonly buffer Values { uint values[]; };
layout(push_constant) uniform Push { uint count; uint multiplier; };
void main() {
  const uint i = gl_GlobalInvocationID.x;
  if (i < count) values[i] = i * multiplier;
}
