// Quantized wide trees (docs/layouts.md), the layouts bvh4q and bvh8q of the layout
// registry: a collapse of the binary tree (layouts/collapse.hpp, either collapse) whose
// child boxes are then stored as 8-bit offsets on a per-node grid with a power-of-two
// cell per axis (core/wide_tree.hpp, QuantNode), after Ylitie, Karras & Laine 2017,
// "Efficient incoherent ray traversal on GPUs through compressed wide BVHs" (HPG),
// section 3.2, for CPU kernels. Every plane is rounded outward, so the kernels visit
// every node the exact boxes would and give the binary kernel's hits bit for bit.
//
// Keys: the collapse's (collapse, max_leaf_size, ct, ci; leaves are always packs of
// four) and leaf=pack|index: packs of four triangles copied in leaf order (as bvh4 and
// bvh8), or triangle indices alone, the kernels reading the scene's own triangles (as
// Embree's triangle4i reads its vertices): 4 bytes per triangle slot against 40.
#pragma once

#include "core/scene.hpp"
#include "core/tree.hpp"
#include "core/wide_tree.hpp"
#include "layouts/collapse.hpp"

namespace bvhlab {

struct QuantizeConfig {
  CollapseConfig collapse;    // pack is 4 whatever it says
  bool index_leaves = false;  // leaf=index
};

// The quantized tree of the exact wide tree `exact` (packs of four) of `scene`: the
// same nodes and leaves, laid out so that each node's inner children and leaves are
// consecutive, except that a leaf of more than 28 triangles, or one whose first pack
// would be past the 32 a node addresses, becomes a node over pieces of it (pieces of
// at most 28 triangles, each with the box of its triangles within the leaf's). A pure
// function of its inputs: the same bytes at any thread count.
template <int W>
WideTree<W> quantize_wide(const WideTree<W>& exact, const Scene& scene, bool index_leaves);

// The collapse of `tree`, quantized.
template <int W>
WideTree<W> quantized_wide(const Tree& tree, const Scene& scene, const QuantizeConfig& cfg, Executor& exec);

}  // namespace bvhlab
