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

// A quantized wide node (layouts/quantize.hpp; Ylitie, Karras, Laine 2017, section 3.2):
// the children's boxes as 8-bit offsets on a grid over the node's own box, with a
// power-of-two cell per axis, so that a node is a third of a WideNode<8> (80 bytes
// against 256) and a half of a WideNode<4> (64 against 128). A child plane decodes as
// origin[a] + float(q) * 2^exp[a]: the product is exact (q <= 255, a normal power of
// two), the sum rounds once, and the encoder rounds every plane outward in that same
// float arithmetic, so a decoded box holds its exact one and no ray misses a child that
// holds its hit (the slab test is monotone in its planes).
//
// Children are addressed from two bases, as in the paper: a node's inner children are
// consecutive nodes from child_base, its leaves consecutive packs of four triangle slots
// from leaf_base. meta[s] says what slot s holds:
//   inner (bit s of `inner` set):  meta = the child's offset from child_base (0..W-1);
//   leaf:                          meta = (packs - 1) << 5 | the leaf's first pack,
//                                  counted from leaf_base / 4 (packs 1..7, first 0..31);
//   empty:                         meta = 0xff (and its quantized box 0..0, never tested).
// A leaf is at most 7 packs (28 triangles) and starts within the node's first 32 packs;
// the encoder turns a bigger or later leaf into a node of its own (quantize.cpp).
template <int W>
struct alignas(W == 4 ? 64 : 16) QuantNode {
  float origin[3];      // the node's box's low corner
  int8_t exp[3];        // the grid cell of axis a is 2^exp[a]
  uint8_t inner;        // bit s: slot s is an inner node
  uint32_t child_base;  // the first inner child's node index
  uint32_t leaf_base;   // the first triangle slot of the node's leaves (a multiple of 4)
  uint8_t meta[W];
  uint8_t qlo[3][W];    // qlo[axis][slot]: low plane, in cells from origin
  uint8_t qhi[3][W];

  static constexpr uint8_t kEmptyMeta = 0xff;
  bool empty(int s) const { return meta[s] == kEmptyMeta; }
  bool is_leaf(int s) const { return !empty(s) && !((inner >> s) & 1u); }
  uint32_t child(int s) const { return child_base + meta[s]; }                 // inner slot
  uint32_t leaf_first(int s) const { return leaf_base + 4u * (meta[s] & 31u); }  // leaf slot
  uint32_t leaf_packs(int s) const { return (uint32_t(meta[s]) >> 5) + 1u; }
  float cell(int a) const { return __builtin_ldexpf(1.f, exp[a]); }
  float decode(int a, uint8_t q) const { return origin[a] + float(q) * cell(a); }
  Aabb box(int s) const {
    return {{decode(0, qlo[0][s]), decode(1, qlo[1][s]), decode(2, qlo[2][s])},
            {decode(0, qhi[0][s]), decode(1, qhi[1][s]), decode(2, qhi[2][s])}};
  }
};
static_assert(sizeof(QuantNode<4>) == 64 && sizeof(QuantNode<8>) == 80);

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
  // A quantized layout (layouts/quantize.hpp): qnodes[i] is nodes[i] with its boxes on
  // the node's grid, what the kernels traverse; `nodes` keeps the exact boxes, for the
  // statistics and for counting the box tests that only the grid let through. Empty
  // for an uncompressed layout.
  bool quantize = false;
  std::vector<QuantNode<W>> qnodes;
  // Leaves hold triangle indices only (refs), and the kernels read the triangles from
  // the scene (as Embree's triangle4i reads its vertices); else packs of four copied in
  // leaf order. Quantized layouts only (leaf=index).
  bool index_leaves = false;
  size_t index_triangles = 0;  // index leaves: distinct scene triangles they read (36 bytes each)

  bool quantized() const { return quantize; }
};

// What traversal reads, in two parts: the nodes (quantized or not) and the leaves
// (triangle indices, and the triangles copied in leaf order, or with index leaves the
// scene's triangles they read, each once).
template <int W>
size_t wide_inner_bytes(const WideTree<W>& t) {
  return t.quantized() ? t.qnodes.size() * sizeof(QuantNode<W>) : t.nodes.size() * sizeof(WideNode<W>);
}
template <int W>
size_t wide_leaf_bytes(const WideTree<W>& t) {
  if (t.index_leaves) return t.refs.size() * sizeof(uint32_t) + t.index_triangles * sizeof(Triangle);
  const size_t per_slot = t.pack == 4 ? sizeof(TrianglePack4) / 4 : sizeof(Triangle);
  return t.refs.size() * (sizeof(uint32_t) + per_slot);
}

// Bytes a wide tree occupies for traversal: nodes, triangle indices and the triangles
// copied in leaf order (as packs of four where the pack is 4; none with index leaves).
template <int W>
size_t wide_memory_bytes(const WideTree<W>& t) {
  return wide_inner_bytes(t) + wide_leaf_bytes(t);
}

}  // namespace bvhlab
