#version 460
#extension GL_GOOGLE_include_directive : require
#extension GL_KHR_shader_subgroup_ballot : require
#extension GL_KHR_shader_subgroup_shuffle : require
#extension GL_EXT_control_flow_attributes : require
// Radix sort for GPUs (bvh/radix_sort.h), pass part 2: each workgroup moves
// its tile's keys to the offsets the digit-major scan gave the tile, stably.
// Each subgroup owns a
// contiguous run of the tile and reads it in rows of its width (coalesced);
// lanes with the same digit in a row find each other with ballots (the
// multisplit of Onesweep, Adinets & Merrill 2022), the lowest of them adds
// their count to the subgroup's count of that digit, and each lane's rank
// is that count before the row plus its peers in lower lanes. An exclusive
// scan over the subgroups, per digit, then orders the runs. The runs tile
// the workgroup's keys only if its subgroups are full (the host checks that
// the subgroup size divides the workgroup; drivers fill subgroups then).
#define WBVH_WORKGROUP WBVH_RADIX_WORKGROUP
#include "bvh/common.glsl"

layout(std430, binding = 0) readonly buffer KeysIn { uint keys_in[]; };
layout(std430, binding = 1) readonly buffer ValuesIn { uint values_in[]; };
layout(std430, binding = 2) writeonly buffer KeysOut { uint keys_out[]; };
layout(std430, binding = 3) writeonly buffer ValuesOut { uint values_out[]; };
layout(std430, binding = 4) readonly buffer Offsets { uint offsets[]; };
layout(push_constant) uniform Push { RadixParams p; };

// Per subgroup a row of digit counts, two 16-bit halves a word (a tile has
// fewer than 65536 keys): first its counts, after the scan its offsets.
const uint kWords = WBVH_RADIX_DIGITS / 2u;
shared uint subgroup_counts[(WBVH_WORKGROUP / WBVH_RADIX_MIN_SUBGROUP) * kWords];
shared uint tile_offsets[WBVH_RADIX_DIGITS];

uint digit_of(uint key) { return (key >> p.shift) & (WBVH_RADIX_DIGITS - 1u); }
uint half_of(uint word, uint digit) { return (word >> ((digit & 1u) * 16u)) & 0xFFFFu; }

void main() {
  const uint tile = gl_WorkGroupID.y * gl_NumWorkGroups.x + gl_WorkGroupID.x;
  if (tile >= p.blocks) return;  // padding of a 2D dispatch: the whole workgroup
  for (uint w = gl_LocalInvocationIndex; w < gl_NumSubgroups * kWords; w += WBVH_WORKGROUP) subgroup_counts[w] = 0u;
  for (uint d = gl_LocalInvocationIndex; d < WBVH_RADIX_DIGITS; d += WBVH_WORKGROUP)
    tile_offsets[d] = offsets[d * p.blocks + tile];
  barrier();

  const uint lane = gl_SubgroupInvocationID;
  const uint row = gl_SubgroupID * kWords;
  const uint first = tile * WBVH_RADIX_TILE + gl_SubgroupID * WBVH_RADIX_ITEMS * gl_SubgroupSize + lane;
  uint keys[WBVH_RADIX_ITEMS], ranks[WBVH_RADIX_ITEMS];
  [[unroll]] for (uint i = 0u; i < WBVH_RADIX_ITEMS; ++i) {
    const bool valid = first + i * gl_SubgroupSize < p.count;
    keys[i] = valid ? keys_in[first + i * gl_SubgroupSize] : 0u;
    const uint digit = digit_of(keys[i]);
    uvec4 peers = subgroupBallot(valid);
    [[unroll]] for (uint b = 0u; b < WBVH_RADIX_BITS; ++b) {
      const bool set = ((digit >> b) & 1u) != 0u;
      const uvec4 lanes = subgroupBallot(set);
      peers &= set ? lanes : ~lanes;
    }
    const uint leader = valid ? subgroupBallotFindLSB(peers) : lane;
    uint before = 0u;
    if (valid && lane == leader)
      before = half_of(atomicAdd(subgroup_counts[row + digit / 2u], subgroupBallotBitCount(peers) << ((digit & 1u) * 16u)),
                       digit);
    ranks[i] = subgroupShuffle(before, leader) + subgroupBallotExclusiveBitCount(peers);
  }
  barrier();

  // Both halves of a word at once: no half's sum reaches 65536.
  for (uint w = gl_LocalInvocationIndex; w < kWords; w += WBVH_WORKGROUP) {
    uint running = 0u;
    for (uint s = 0u; s < gl_NumSubgroups; ++s) {
      const uint count = subgroup_counts[s * kWords + w];
      subgroup_counts[s * kWords + w] = running;
      running += count;
    }
  }
  barrier();

  [[unroll]] for (uint i = 0u; i < WBVH_RADIX_ITEMS; ++i) {
    const uint index = first + i * gl_SubgroupSize;
    if (index < p.count) {
      const uint digit = digit_of(keys[i]);
      const uint slot = tile_offsets[digit] + half_of(subgroup_counts[row + digit / 2u], digit) + ranks[i];
      keys_out[slot] = keys[i];
      values_out[slot] = values_in[index];
    }
  }
}
