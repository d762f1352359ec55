// What a layout is (docs/layouts.md, the result JSON's `layout` block): node and leaf
// counts, how full the nodes are, the bytes traversal reads, and the SAH of the wide
// tree:
//   C = ct * sum_nodes SA(n)/SA(root) + ci * sum_leaves SA(l)/SA(root) * count(l)
// over wide nodes n (the root's area is the tree's box, every other node's the box its
// parent holds for it) and leaf slots l: the binary SAH of metrics/sah.hpp with wide
// nodes for inner nodes, so a node visit costs ct whatever the width. For width 2 it is
// the binary SAH; a collapse of a binary tree never has more node terms.
#pragma once

#include <cstddef>
#include <cstdint>

#include "core/tree.hpp"
#include "core/wide_tree.hpp"
#include "metrics/sah.hpp"

namespace bvhlab {

struct LayoutStats {
  uint32_t width = 2;
  size_t nodes = 0;        // inner nodes (binary) / wide nodes
  size_t leaves = 0;
  double fill_rate = 0.0;  // used child slots / (nodes x width); 1 for a binary tree
  size_t memory_bytes = 0;
  size_t inner_bytes = 0;  // of memory_bytes: the nodes (every node of a binary tree)
  size_t leaf_bytes = 0;   // of memory_bytes: triangle indices and triangles in leaf order
  SahResult sah;           // on the boxes traversal tests (a quantized tree's grid boxes)
  // Quantized layouts: the SAH on the exact boxes, and the area the grid adds:
  // sum of grid child-box areas / sum of exact ones, and the mean of grid / exact - 1
  // over child boxes of positive area.
  bool quantized = false;
  SahResult sah_exact;
  double grid_area_ratio = 1.0;
  double grid_mean_area_increase = 0.0;
};

template <int W>
LayoutStats wide_stats(const WideTree<W>& t, float ct = 1.f, float ci = 1.f);
// The binary tree as a layout: its inner nodes and leaves, memory as tree_memory_bytes.
LayoutStats binary_layout_stats(const Tree& t, float ct = 1.f, float ci = 1.f);

}  // namespace bvhlab
