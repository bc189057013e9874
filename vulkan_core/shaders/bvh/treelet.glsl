// Shared by the treelet restructuring kernels (bvh/README.md, "Treelet
// restructuring"): they run after PLOC++, recorded behind its iterations,
// and do nothing until its list has one cluster left.
bool ploc_finished(uint iterations, uint count_even, uint count_odd) {
  return iterations > 0u && ((iterations & 1u) == 0u ? count_even : count_odd) <= 1u;
}

// Treelets are restructured at the nodes of at least this many triangles
// below them (fewer than 3: two entries, one topology).
uint treelet_least_triangles(uint min_triangles) { return max(min_triangles, 3u); }
uint triangles_below(uvec2 collapse_values) { return collapse_values.y & ~WBVH_COLLAPSIBLE; }
