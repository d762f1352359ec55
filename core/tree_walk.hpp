// The walks over the common tree that several parts need, written once. They rest on
// the layout of docs/tree-format.md: a node's children are at `first` and `first + 1`,
// both after it, so a forward sweep meets every parent before its children and a
// reverse sweep every child before its parent.
#pragma once

#include <algorithm>
#include <cstdint>
#include <vector>

#include "core/error.hpp"
#include "core/tree.hpp"

namespace bvhlab {

// The depth of every node (the root's is 0) by one forward sweep, and the largest
// depth it gave (that of the deepest leaf). It checks what the sweep relies on, so
// that a corrupt tree is an error here and never an out-of-bounds read later: an inner
// node's children come after it and inside the node array, a leaf's references inside
// the reference array.
struct NodeDepths {
  std::vector<uint32_t> depth;
  uint32_t max = 0;
};

inline NodeDepths node_depths(const Tree& tree) {
  const uint64_t m = tree.nodes.size();
  NodeDepths d;
  d.depth.assign(m, 0);
  for (uint64_t i = 0; i < m; ++i) {
    const Node& n = tree.nodes[i];
    if (n.is_leaf()) {
      BVHLAB_CHECK_LE(uint64_t(n.first) + n.count, uint64_t(tree.refs.size()));
      continue;
    }
    BVHLAB_CHECK_LT(i, uint64_t(n.first));
    BVHLAB_CHECK_LT(uint64_t(n.first) + 1, m);
    const uint32_t child = d.depth[i] + 1;
    d.depth[n.first] = d.depth[n.first + 1] = child;
    d.max = std::max(d.max, child);
  }
  return d;
}

// Writes a tree into `nodes` in the common layout from any source tree whose nodes are
// named by Src: depth first, left before right, a node's two children appended together
// when it is written (so they are adjacent and after it). visit(src, node) writes the
// output node for `src` and returns false for a leaf (which it writes whole), or fills
// kids[0], kids[1] with its children and returns true for an inner node (its first and
// count are set here).
template <class Src, class Visit>
void relayout_depth_first(NodeArray& nodes, Src root, Visit&& visit) {
  struct Entry {
    Src src;
    uint32_t slot;
  };
  std::vector<Entry> stack{{root, 0u}};
  nodes.emplace_back();
  Src kids[2];
  while (!stack.empty()) {
    const Entry e = stack.back();
    stack.pop_back();
    if (!visit(e.src, nodes[e.slot], kids)) continue;
    const uint32_t c = static_cast<uint32_t>(nodes.size());
    nodes[e.slot].first = c;
    nodes[e.slot].count = 0;
    nodes.emplace_back();
    nodes.emplace_back();
    stack.push_back({kids[1], c + 1});
    stack.push_back({kids[0], c});
  }
}

}  // namespace bvhlab
