#version 460
#extension GL_GOOGLE_include_directive : require
#define WBVH_CWBVH 1
#include "trace/traverse_kernel.glsl"
