// Child ordering in Slang, the twin of trace/child_order.glsl: the optimal
// sorting networks that order a node's hit children near to far, one type
// per arity (IWideNode: its child count and its network), so the traversal
// is a generic instantiated per arity (scheduler.slang) and its loops over
// children unroll with compile-time bounds.

// The children of one node after the box tests: entry distances (kInfinity
// for a miss) and references. Sized for the widest node so one type serves
// every arity; only [0, Node.kChildren) is used.
struct ChildHits {
  float entry[8];
  uint ref[8];

  [mutating]
  void compare_exchange(int i, int j) {
    if (entry[j] < entry[i]) {
      const float te = entry[i];
      entry[i] = entry[j];
      entry[j] = te;
      const uint tr = ref[i];
      ref[i] = ref[j];
      ref[j] = tr;
    }
  }
}

// A wide node of one arity: how many children it has and the optimal sorting
// network that orders them near to far.
interface IWideNode {
  static const uint kChildren;
  static void sort(inout ChildHits hits);
}

struct WideNode2 : IWideNode {
  static const uint kChildren = 2;
  static void sort(inout ChildHits h) { h.compare_exchange(0, 1); }
}

struct WideNode4 : IWideNode {
  static const uint kChildren = 4;
  static void sort(inout ChildHits h) {
    h.compare_exchange(0, 1); h.compare_exchange(2, 3); h.compare_exchange(0, 2); h.compare_exchange(1, 3);
    h.compare_exchange(1, 2);
  }
}

struct WideNode6 : IWideNode {
  static const uint kChildren = 6;
  static void sort(inout ChildHits h) {
    h.compare_exchange(0, 5); h.compare_exchange(1, 3); h.compare_exchange(2, 4); h.compare_exchange(1, 2);
    h.compare_exchange(3, 4); h.compare_exchange(0, 3); h.compare_exchange(2, 5); h.compare_exchange(0, 1);
    h.compare_exchange(2, 3); h.compare_exchange(4, 5); h.compare_exchange(1, 2); h.compare_exchange(3, 4);
  }
}

struct WideNode8 : IWideNode {
  static const uint kChildren = 8;
  static void sort(inout ChildHits h) {
    h.compare_exchange(0, 2); h.compare_exchange(1, 3); h.compare_exchange(4, 6); h.compare_exchange(5, 7);
    h.compare_exchange(0, 4); h.compare_exchange(1, 5); h.compare_exchange(2, 6); h.compare_exchange(3, 7);
    h.compare_exchange(0, 1); h.compare_exchange(2, 3); h.compare_exchange(4, 5); h.compare_exchange(6, 7);
    h.compare_exchange(2, 4); h.compare_exchange(3, 5); h.compare_exchange(1, 4); h.compare_exchange(3, 6);
    h.compare_exchange(1, 2); h.compare_exchange(3, 4); h.compare_exchange(5, 6);
  }
}
