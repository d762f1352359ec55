// The node layout and task structure shared by the top-down builders (median,
// sweep_sah, binned_sah) and usable by any builder that emits a binary tree.
//
// Layout (docs/tree-format.md): node 0 is the root, an inner node's children are the pair
// `first`, `first + 1`, both after the parent. Within one task, a node's children are
// appended as a pair when it is split and its left subtree is finished before its
// right one (depth-first, pairs adjacent). Subtrees above a size threshold are built
// by their own tasks into their own SubtreeBuffer, and flatten_subtrees() joins the
// buffers in a fixed order. Where the tasks are cut depends on primitive counts only,
// never on the thread count or on which task finishes first, so the tree bytes are the
// same for any number of threads: the determinism rule of core/executor.hpp.
//
// Leaves reference contiguous ranges [begin, end) of the builder's own primitive
// order, so once the build is done the reference array is that order itself.
#pragma once

#include <tbb/parallel_for.h>
#include <tbb/task_group.h>

#include <cstdint>
#include <limits>
#include <memory>
#include <utility>
#include <vector>

#include "builders/detail/huge_pages.hpp"
#include "core/parallel.hpp"
#include "core/error.hpp"
#include "core/tree.hpp"

namespace bvhlab::detail {

// One task's part of a tree: nodes[0] is the subtree's root. Inner nodes index into the
// same vector. A `Link` marks a slot whose node is really the root of another buffer.
struct SubtreeBuffer {
  struct Link {
    uint32_t slot;
    std::unique_ptr<SubtreeBuffer> sub;
  };
  std::vector<Node> nodes;
  std::vector<Link> links;  // in the order the slots were linked (fixed by the build)
};

inline size_t subtree_node_count(const SubtreeBuffer& b) {
  size_t n = b.nodes.size();
  for (const auto& l : b.links) n += subtree_node_count(*l.sub) - 1;  // its root replaces the slot
  return n;
}

namespace internal {
// Writes buffer `b` into out: its root at `slot`, its local node j >= 1 at base + j - 1,
// then each link's buffer after the previous one's region. A link's root overwrites
// the placeholder its parent copied there, which is why links go after the copy.
inline void flatten_into(const SubtreeBuffer& b, Node* out, uint32_t slot, uint32_t base) {
  auto place = [&](uint32_t j) { return j == 0 ? slot : base + j - 1; };
  for (uint32_t j = 0; j < b.nodes.size(); ++j) {
    Node n = b.nodes[j];
    if (!n.is_leaf()) n.first = place(n.first);
    out[place(j)] = n;
  }
  if (b.links.empty()) return;
  std::vector<uint32_t> link_base(b.links.size());
  uint32_t next = base + static_cast<uint32_t>(b.nodes.size()) - 1;
  for (size_t i = 0; i < b.links.size(); ++i) {
    link_base[i] = next;
    next += static_cast<uint32_t>(subtree_node_count(*b.links[i].sub)) - 1;
  }
  par::for_each_index(b.links.size(), [&](size_t i) {
    flatten_into(*b.links[i].sub, out, place(b.links[i].slot), link_base[i]);
  });
}
}  // namespace internal

// Joins a buffer tree into one node array: the root buffer first, then each linked
// buffer (depth-first, in link order) in the region after everything placed before it,
// so every child index stays greater than its parent's. The positions are computed
// from the buffer sizes before copying, so the copy runs in parallel and the result
// is the same as a sequential depth-first concatenation.
inline void flatten_subtrees(const SubtreeBuffer& root, NodeArray& out) {
  BVHLAB_CHECK(!root.nodes.empty());
  const size_t n = subtree_node_count(root);
  out.clear();
  reserve_huge(out, n);  // 4 KiB first-touch faults were most of the copy's time
  out.resize(n);
  internal::flatten_into(root, out.data(), 0, 1);
}

// Sets every inner box to the union of its children's, bottom-up. Valid for any tree in
// the SPEC layout (children after parents, so a reverse sweep sees children first).
// Use it after writing leaf boxes from their references: the result satisfies
// invariant 1 (parent contains children exactly in float) by construction.
inline void refit_inner_bounds(NodeArray& nodes) {
  for (size_t i = nodes.size(); i-- > 0;) {
    Node& n = nodes[i];
    if (n.is_leaf()) continue;
    n.bounds = merge(nodes[n.first].bounds, nodes[n.first + 1].bounds);
  }
}

// Node box of a leaf over `count` references, as the union of their boxes.
template <class BoxOf>
Aabb leaf_bounds(uint32_t first, uint32_t count, BoxOf&& box_of) {
  Aabb b;
  for (uint32_t k = first; k < first + count; ++k) b.extend(box_of(k));
  return b;
}

inline Node make_leaf(const Aabb& bounds, uint32_t first, uint32_t count) {
  BVHLAB_CHECK(count > 0);
  Node n;
  n.bounds = bounds;
  n.first = first;
  n.count = count;
  return n;
}

inline Node make_inner(const Aabb& bounds, uint32_t first_child) {
  Node n;
  n.bounds = bounds;
  n.first = first_child;
  n.count = 0;
  return n;
}

struct TopDownOptions {
  // A subtree with more primitives than this gets its own task (and buffer); at or
  // below it, the subtree is built sequentially by the task that reached it. A count
  // threshold, not a thread count: the layout must not depend on the machine.
  uint32_t spawn_above = par::kSubtreeGrain;
};

// Generic top-down recursion. Splitter requirements:
//   using Item = ...;  with members `uint32_t begin, end; Aabb bounds;` (the node's box,
//                      the union of the boxes of primitives begin..end-1)
//   bool split(const Item& node, Item& left, Item& right) const;
//     false: make `node` a leaf over [begin, end). true: left and right partition
//     [begin, end) into two non-empty ranges, left first. Called concurrently on
//     disjoint ranges, so it may only touch its range's part of shared arrays.
// Returns the nodes in the tree file's layout; leaf `first` indexes the splitter's order.
template <class Splitter>
class TopDownBuild {
 public:
  using Item = typename Splitter::Item;

  TopDownBuild(const Splitter& s, TopDownOptions opt) : s_(s), opt_(opt) {}

  void run(const Item& root, NodeArray& out) {
    SubtreeBuffer buf;
    buf.nodes.resize(1);
    run_task(buf, 0, root);
    flatten_subtrees(buf, out);
  }

 private:
  static uint32_t size(const Item& it) { return it.end - it.begin; }

  void run_task(SubtreeBuffer& buf, uint32_t slot, Item item) const {
    // The larger child stays in this task (a loop, so a chain of lopsided splits does
    // not nest tasks); the smaller one, with at most half the primitives, gets a task.
    tbb::task_group tg;
    while (size(item) > opt_.spawn_above) {
      Item l, r;
      if (!s_.split(item, l, r)) {
        buf.nodes[slot] = make_leaf(item.bounds, item.begin, size(item));
        tg.wait();
        return;
      }
      BVHLAB_CHECK(size(l) > 0 && size(r) > 0);
      const uint32_t c = static_cast<uint32_t>(buf.nodes.size());
      buf.nodes.resize(c + 2);
      buf.nodes[slot] = make_inner(item.bounds, c);
      const bool left_small = size(l) <= size(r);
      auto sub = std::make_unique<SubtreeBuffer>();
      sub->nodes.resize(1);
      SubtreeBuffer* sp = sub.get();
      buf.links.push_back({left_small ? c : c + 1, std::move(sub)});
      Item small = left_small ? l : r;
      tg.run([this, sp, small] { run_task(*sp, 0, small); });
      item = left_small ? r : l;
      slot = left_small ? c + 1 : c;
    }
    run_sequential(buf, slot, item);
    tg.wait();
  }

  // Explicit stack: a degenerate input may give a tree as deep as it has primitives.
  void run_sequential(SubtreeBuffer& buf, uint32_t slot, const Item& root) const {
    struct Entry {
      uint32_t slot;
      Item item;
    };
    std::vector<Entry> stack;
    stack.push_back({slot, root});
    while (!stack.empty()) {
      Entry e = std::move(stack.back());
      stack.pop_back();
      Item l, r;
      if (!s_.split(e.item, l, r)) {
        buf.nodes[e.slot] = make_leaf(e.item.bounds, e.item.begin, size(e.item));
        continue;
      }
      BVHLAB_CHECK(size(l) > 0 && size(r) > 0);
      const uint32_t c = static_cast<uint32_t>(buf.nodes.size());
      buf.nodes.resize(c + 2);
      buf.nodes[e.slot] = make_inner(e.item.bounds, c);
      stack.push_back({c + 1, std::move(r)});
      stack.push_back({c, std::move(l)});
    }
  }

  const Splitter& s_;
  TopDownOptions opt_;
};

template <class Splitter>
void build_top_down(const Splitter& s, const typename Splitter::Item& root, NodeArray& out,
                    TopDownOptions opt = {}) {
  TopDownBuild<Splitter>(s, opt).run(root, out);
}

}  // namespace bvhlab::detail
