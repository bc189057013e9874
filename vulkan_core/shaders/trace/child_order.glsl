// Child ordering: optimal sorting networks (one per ARITY) that order a
// node's hit children near to far by entry distance. A macro, so it sorts the
// caller's arrays in place: `entry` (distances, kInfinity for a miss) and
// `ref` (references), both sized 8; only [0, ARITY) is sorted.
#ifndef WBVH_TRACE_CHILD_ORDER_GLSL
#define WBVH_TRACE_CHILD_ORDER_GLSL

#define COMPARE_EXCHANGE(i, j)                               \
  if (entry[j] < entry[i]) {                                 \
    const float te = entry[i];                               \
    entry[i] = entry[j];                                     \
    entry[j] = te;                                           \
    const uint tr = ref[i];                                  \
    ref[i] = ref[j];                                         \
    ref[j] = tr;                                             \
  }

#define SORT_CHILDREN_NEAR_TO_FAR()                                                                          \
  if (ARITY == 2u) {                                                                                         \
    COMPARE_EXCHANGE(0, 1)                                                                                   \
  } else if (ARITY == 4u) {                                                                                  \
    COMPARE_EXCHANGE(0, 1) COMPARE_EXCHANGE(2, 3) COMPARE_EXCHANGE(0, 2) COMPARE_EXCHANGE(1, 3)              \
    COMPARE_EXCHANGE(1, 2)                                                                                   \
  } else if (ARITY == 6u) {                                                                                  \
    COMPARE_EXCHANGE(0, 5) COMPARE_EXCHANGE(1, 3) COMPARE_EXCHANGE(2, 4) COMPARE_EXCHANGE(1, 2)              \
    COMPARE_EXCHANGE(3, 4) COMPARE_EXCHANGE(0, 3) COMPARE_EXCHANGE(2, 5) COMPARE_EXCHANGE(0, 1)              \
    COMPARE_EXCHANGE(2, 3) COMPARE_EXCHANGE(4, 5) COMPARE_EXCHANGE(1, 2) COMPARE_EXCHANGE(3, 4)              \
  } else if (ARITY == 8u) {                                                                                  \
    COMPARE_EXCHANGE(0, 2) COMPARE_EXCHANGE(1, 3) COMPARE_EXCHANGE(4, 6) COMPARE_EXCHANGE(5, 7)              \
    COMPARE_EXCHANGE(0, 4) COMPARE_EXCHANGE(1, 5) COMPARE_EXCHANGE(2, 6) COMPARE_EXCHANGE(3, 7)              \
    COMPARE_EXCHANGE(0, 1) COMPARE_EXCHANGE(2, 3) COMPARE_EXCHANGE(4, 5) COMPARE_EXCHANGE(6, 7)              \
    COMPARE_EXCHANGE(2, 4) COMPARE_EXCHANGE(3, 5) COMPARE_EXCHANGE(1, 4) COMPARE_EXCHANGE(3, 6)              \
    COMPARE_EXCHANGE(1, 2) COMPARE_EXCHANGE(3, 4) COMPARE_EXCHANGE(5, 6)                                     \
  }

#endif
