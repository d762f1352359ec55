// The collapses (docs/layouts.md), the layouts bvh4 and bvh8 of the layout registry
// (layouts/layout.hpp): a 4- or 8-wide tree derived from the binary tree by a
// deterministic collapse (layouts/collapse.cpp):
//   collapse=greedy  open the inner child of largest surface area until the node is full
//                    (Wald, Benthin, Boulos 2008; Embree's BVH4/BVH8 builders); the
//                    binary leaves stay leaves;
//   collapse=sah     the SAH-optimal collapse by dynamic programming over the binary tree
//                    (Ylitie, Karras, Laine 2017, section 4.1), which may also merge a
//                    subtree of up to max_leaf_size triangles into one leaf. A leaf
//                    costs ci per pack of `pack` triangles it starts (the SIMD kernels
//                    test four at once, so 1..4 triangles cost the same); pack=1 is the
//                    paper's cost per triangle.
// The keys of both (`bvh8:collapse=greedy,pack=1`) are CollapseConfig's fields.
#pragma once

#include <cstdint>

#include <vector>

#include "core/executor.hpp"
#include "core/params.hpp"
#include "core/tree.hpp"
#include "core/wide_tree.hpp"

namespace bvhlab {

// How binary nodes become wide ones.
enum class Collapse { Greedy, Sah };
inline const char* to_string(Collapse c) { return c == Collapse::Greedy ? "greedy" : "sah"; }

struct CollapseConfig {
  Collapse collapse = Collapse::Sah;
  uint32_t max_leaf_size = 8;  // sah: the largest leaf a merge may make
  uint32_t pack = 4;           // leaves start at multiples of this; sah: a leaf costs ci per started pack
  float ct = 1.f;              // sah: cost of a wide-node visit
  float ci = 1.f;              // sah: cost of one triangle test
};

// The typed API: the collapse of `tree` (any builder's, spatial splits included) to
// width W. Deterministic: the same tree gives the same wide tree, bytes and all, at any
// thread count (the plan is a serial walk; only writing the planned nodes is parallel).
// An empty tree gives an empty wide tree. Without an executor: one thread.
// The wide tree's spatial_splits is the binary tree's.
template <int W>
WideTree<W> collapse_wide(const Tree& tree, const CollapseConfig& cfg, Executor& exec);
template <int W>
WideTree<W> collapse_wide(const Tree& tree, const CollapseConfig& cfg);

// The keys of CollapseConfig (collapse, max_leaf_size, pack, ct, ci), for the layouts
// that collapse; without `pack` where a layout fixes it.
std::vector<Param<CollapseConfig>> collapse_params(bool with_pack);

}  // namespace bvhlab
