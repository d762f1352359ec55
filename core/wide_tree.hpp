// Wide trees (docs/layouts.md): 4 or 8 children per node, derived in memory from the
// binary tree (core/tree.hpp stays the canonical format, the file and the checker) by a
// deterministic collapse (layouts/collapse.hpp), for traversal kernels that test
// one ray against all children of a node at once (Wald, Benthin, Boulos 2008; Dammertz
// et al. 2008).
//
// A node holds its children's boxes as a structure of arrays, one row of W floats per
// axis and side, so that one SIMD load gives one slab plane of every child. A child is
// either another wide node (count 0) or a leaf (count > 0 triangles from `first` in the
// tree's own triangle order); an unused slot has count 0 and child kEmptySlot and an
// empty box (+inf min, -inf max), which no ray enters, so kernels need no mask for it.
//
// Leaves start at a multiple of the layout's pack (4 by default): the SIMD kernels test
// a leaf's triangles four at a time from packs of four stored side by side
// (TrianglePack4), and the slots past a leaf's count up to the next multiple are
// padding (kEmptySlot in refs), never tested.
//
// Bytes: a WideNode<4> is 128 (96 of boxes, 16 of child words, 16 of counts), a
// WideNode<8> 256; per triangle slot (padding included) 4 bytes of scene index and the
// triangle copied in leaf order for the kernels, 40 bytes in a pack (36 of vertices, 4
// of index), so that a leaf reads consecutive memory.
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

// Four triangles side by side: v[k][lane], k = v0.x, v0.y, v0.z, v1.x, ..., v2.z.
struct alignas(32) TrianglePack4 {
  float v[9][4];
  uint32_t id[4];
};
static_assert(sizeof(TrianglePack4) == 160);

template <int W>
struct WideTree {
  static constexpr int kWidth = W;
  uint32_t pack = 4;               // leaves start at multiples of this (1 or 4)
  // A triangle may be in several leaves (clipped to each): spatial splits of the binary
  // tree it was collapsed from (Tree::spatial_splits), or of the builder that made it.
  bool spatial_splits = false;
  // nodes[0] is the root; a child's index is above its parent's. Written once each by
  // the collapse, so not filled on allocation (core/tree.hpp, NoFillAllocator).
  std::vector<WideNode<W>, NoFillAllocator<WideNode<W>>> nodes;
  std::vector<uint32_t> refs;      // scene triangle index of each triangle slot, leaf by leaf
  Aabb bounds;                     // the root's box (the binary root's)
};

// Bytes a wide tree occupies for traversal: nodes, triangle indices and the triangles
// copied in leaf order (as packs of four where the pack is 4).
template <int W>
size_t wide_memory_bytes(const WideTree<W>& t) {
  const size_t per_slot = t.pack == 4 ? sizeof(TrianglePack4) / 4 : sizeof(Triangle);
  return t.nodes.size() * sizeof(WideNode<W>) + t.refs.size() * (sizeof(uint32_t) + per_slot);
}

}  // namespace bvhlab
