// Wide trees (docs/layouts.md): 4 or 8 children per node, derived in memory from the
// binary tree (core/tree.hpp stays the canonical format, the file and the checker) by a
// deterministic collapse (builders/collapse_wide.hpp), for traversal kernels that test
// one ray against all children of a node at once (Wald, Benthin, Boulos 2008; Dammertz
// et al. 2008).
//
// A node holds its children's boxes as a structure of arrays, one row of W floats per
// axis and side, so that one SIMD load gives one slab plane of every child. A child is
// either another wide node (count 0) or a leaf (count > 0 triangles from `first` in the
// tree's own triangle order); an unused slot has count 0 and child kEmptySlot and an
// empty box (+inf min, -inf max), which no ray enters, so kernels need no mask for it.
//
// Bytes: a WideNode<4> is 128 (96 of boxes, 16 of child words, 16 of counts), a
// WideNode<8> 256; triangles are stored once more in leaf order, 36 bytes each, beside
// their 4-byte scene indices, so that a leaf reads consecutive memory.
#pragma once

#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "core/geometry.hpp"
#include "core/tree.hpp"

namespace bvhlab {

inline constexpr uint32_t kEmptySlot = UINT32_MAX;

template <int W>
struct alignas(64) WideNode {
  float lo[3][W];      // lo[axis][slot]
  float hi[3][W];
  uint32_t child[W];   // inner: node index; leaf: first triangle; empty: kEmptySlot
  uint32_t count[W];   // 0: inner (or empty) slot; > 0: a leaf of that many triangles

  bool empty(int s) const { return count[s] == 0 && child[s] == kEmptySlot; }
  bool is_leaf(int s) const { return count[s] != 0; }
  Aabb box(int s) const { return {{lo[0][s], lo[1][s], lo[2][s]}, {hi[0][s], hi[1][s], hi[2][s]}}; }
  void set_box(int s, const Aabb& b) {
    for (int a = 0; a < 3; ++a) {
      lo[a][s] = (&b.min.x)[a];
      hi[a][s] = (&b.max.x)[a];
    }
  }
  void clear() {
    for (int s = 0; s < W; ++s) {
      set_box(s, Aabb::empty());
      child[s] = kEmptySlot;
      count[s] = 0;
    }
  }
};
static_assert(sizeof(WideNode<4>) == 128 && sizeof(WideNode<8>) == 256);

// How a wide tree was derived from its binary tree.
enum class Collapse { Greedy, Sah };
inline const char* to_string(Collapse c) { return c == Collapse::Greedy ? "greedy" : "sah"; }

template <int W>
struct WideTree {
  static constexpr int kWidth = W;
  // nodes[0] is the root; a child's index is above its parent's. Written once each by
  // the collapse, so not filled on allocation (core/tree.hpp, NoFillAllocator).
  std::vector<WideNode<W>, NoFillAllocator<WideNode<W>>> nodes;
  std::vector<uint32_t> refs;      // scene triangle index of each triangle slot, leaf by leaf
  Aabb bounds;                     // the root's box (the binary root's)
};

// Bytes a wide tree occupies for traversal: nodes, triangle indices and the triangles
// copied in leaf order.
template <int W>
size_t wide_memory_bytes(const WideTree<W>& t) {
  return t.nodes.size() * sizeof(WideNode<W>) + t.refs.size() * (sizeof(uint32_t) + sizeof(Triangle));
}

}  // namespace bvhlab
