// The working form of the passes that restructure a tree (treelet, reinsert): the input's
// nodes linked by index instead of by position, so that a subtree can move without moving
// nodes. Leaves are the input's leaves, kept whole under their input node ids (their
// references are copied at the end, spatial-split repeats included); inner nodes keep
// their input ids too and are reused, never allocated, by a restructuring. At the end
// the linked tree is written back in the common layout with the SAH leaf collapse.
#pragma once

#include <cstdint>
#include <limits>
#include <vector>

#include <utility>

#include "builders/builder.hpp"
#include "builders/detail/huge_pages.hpp"
#include "core/error.hpp"
#include "core/tree.hpp"
#include "core/tree_walk.hpp"
#include "metrics/sah.hpp"

namespace bvhlab::detail {

inline constexpr uint32_t kNoNode = std::numeric_limits<uint32_t>::max();

// Fills box, left and right (kNoNode for leaves) from `in`, indexed by its node ids, and
// calls visit(i) for every node, children before parents, once its box and links are
// set. Inner boxes become the union of their children's: always valid, never worse, and
// a restructuring that only regroups a subtree then never changes a box its ancestors
// contain, so a box can be refit by union alone.
template <class Visit>
void load_links(const Tree& in, std::vector<Aabb>& box, std::vector<uint32_t>& left, std::vector<uint32_t>& right,
                Visit&& visit) {
  const uint32_t m = static_cast<uint32_t>(in.nodes.size());
  reserve_huge(box, m);
  reserve_huge(left, m);
  reserve_huge(right, m);
  box.resize(m);
  left.assign(m, kNoNode);
  right.assign(m, kNoNode);
  // Children come after their parent (docs/tree-format.md): a reverse sweep is bottom-up.
  for (uint32_t i = m; i-- > 0;) {
    const Node& n = in.nodes[i];
    if (n.is_leaf()) {
      box[i] = n.bounds;
    } else {
      BVHLAB_CHECK_LT(i, n.first);
      BVHLAB_CHECK_LT(uint64_t(n.first) + 1, uint64_t(m));
      left[i] = n.first;
      right[i] = n.first + 1;
      box[i] = merge(box[n.first], box[n.first + 1]);
    }
    visit(i);
  }
}

// Writes the linked tree below `root` in the common layout, depth first, left before
// right. collapses(w) says whether inner node w becomes one leaf of all the references
// below it (in left-to-right order); input leaves stay leaves.
template <class Collapses>
Tree emit_links(const Tree& in, uint32_t root, const std::vector<Aabb>& box, const std::vector<uint32_t>& left,
                const std::vector<uint32_t>& right, Collapses&& collapses) {
  Tree out;
  out.spatial_splits = in.spatial_splits;
  if (in.nodes.empty()) return out;
  reserve_huge(out.nodes, in.nodes.size());
  reserve_huge(out.refs, in.refs.size());
  std::vector<uint32_t> gather;
  relayout_depth_first(out.nodes, root, [&](uint32_t w, Node& node, uint32_t kids[2]) {
    node.bounds = box[w];
    if (left[w] != kNoNode && !collapses(w)) {
      kids[0] = left[w];
      kids[1] = right[w];
      return true;
    }
    node.first = static_cast<uint32_t>(out.refs.size());
    gather.push_back(w);
    while (!gather.empty()) {  // the subtree's leaves, left to right
      const uint32_t g = gather.back();
      gather.pop_back();
      if (left[g] == kNoNode) {
        const Node& leaf = in.nodes[g];
        out.refs.insert(out.refs.end(), in.refs.begin() + leaf.first, in.refs.begin() + leaf.first + leaf.count);
      } else {
        gather.push_back(right[g]);
        gather.push_back(left[g]);
      }
    }
    node.count = static_cast<uint32_t>(out.refs.size()) - node.first;
    return false;
  });
  return out;
}

// A restructuring pass's last guard: `out` replaces `tree` only where the SAH metric,
// which sums in another order than the pass's own costs, is lower or equal.
inline void keep_if_not_worse(Tree& tree, Tree&& out, const CommonConfig& common) {
  if (sah_cost(out, common.ct, common.ci).cost <= sah_cost(tree, common.ct, common.ci).cost) tree = std::move(out);
}

}  // namespace bvhlab::detail
