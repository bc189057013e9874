#version 460
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_shader_realtime_clock : require
#define WBVH_SHADER_CLOCK 1
#define WBVH_CWBVH 1
#include "trace/traverse_kernel.glsl"
