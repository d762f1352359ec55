// Collapse of a binary tree to a wide one: greedy (Wald, Benthin, Boulos 2008, "Getting
// rid of packets", section 3) and SAH-optimal by dynamic programming (Ylitie, Karras,
// Laine 2017, "Efficient incoherent ray traversal on GPUs through compressed wide BVHs",
// HPG, section 4.1). See collapse.hpp for the rules and docs/layouts.md for the cost
// that the SAH collapse minimizes. Registered as the layouts bvh4 and bvh8.
//
// Both are serial walks of the binary tree with every tie broken by position (the first
// of equal children, the smaller left share of equal splits), so the wide tree is a pure
// function of the binary tree and the config: the same bytes at any thread count.
#include "layouts/collapse.hpp"

#include <algorithm>
#include <limits>
#include <utility>

#include "core/error.hpp"
#include "core/parallel.hpp"
#include "builders/detail/huge_pages.hpp"
#include "layouts/layout.hpp"

namespace bvhlab {

std::vector<Param<CollapseConfig>> collapse_params(bool with_pack) {
  std::vector<Param<CollapseConfig>> ps{choice_param(&CollapseConfig::collapse, "collapse",
                       std::vector<std::pair<std::string, Collapse>>{{"sah", Collapse::Sah}, {"greedy", Collapse::Greedy}},
                       "sah: SAH-optimal by dynamic programming (Ylitie et al. 2017); greedy: open the largest child "
                       "(Wald et al. 2008)"),
          integer_param(&CollapseConfig::max_leaf_size, "max_leaf_size", uint32_t(1), uint32_t(255),
                        "sah: the largest leaf that merging a subtree may make (binary leaves stay whole)"),
          number_param(&CollapseConfig::ct, "ct", 0.f, 1e6f, "sah: cost of a wide-node visit"),
          number_param(&CollapseConfig::ci, "ci", 0.f, 1e6f, "sah: cost of one triangle test")};
  if (with_pack)
    ps.insert(ps.begin() + 2,
              choice_param(&CollapseConfig::pack, "pack",
                           std::vector<std::pair<std::string, uint32_t>>{{"4", 4u}, {"1", 1u}},
                           "leaves start at multiples of this, for the SIMD kernels' four-triangle tests (1: no "
                           "padding, triangle by triangle)"));
  return ps;
}

namespace {

// References below each binary node (duplicates of spatial splits counted).
detail::HugeBuffer<uint32_t> subtree_refs(const Tree& tree) {
  detail::HugeBuffer<uint32_t> refs = detail::huge_buffer<uint32_t>(tree.nodes.size());
  for (size_t k = tree.nodes.size(); k-- > 0;) {  // children above parents: bottom-up
    const Node& n = tree.nodes[k];
    refs[k] = n.is_leaf() ? n.count : refs[n.first] + refs[n.first + 1];
  }
  return refs;
}

// Emits the wide tree from the slots each binary node resolves to; `slots_of` gives,
// for a binary inner node that becomes a wide node, the binary nodes of its children in
// order (each a leaf or another wide node, as `is_leaf_slot` says). Two passes: a serial
// walk plans every node (its slots, where each child node and leaf range goes, depth
// first, first slot first), then the nodes and triangle indices are written in
// parallel, each to its planned place, so the bytes do not depend on the threads.
template <int W, class SlotsOf, class IsLeafSlot>
WideTree<W> emit(const Tree& tree, uint32_t pack, SlotsOf&& slots_of, IsLeafSlot&& is_leaf_slot, Executor& exec) {
  WideTree<W> out;
  out.pack = pack;
  out.spatial_splits = tree.spatial_splits;
  if (tree.nodes.empty()) return out;
  out.bounds = tree.nodes[0].bounds;
  const detail::HugeBuffer<uint32_t> below = subtree_refs(tree);
  struct Slot {
    uint32_t binary;
    uint32_t target;  // child node index, or the leaf's first triangle slot
    bool leaf;
  };
  // W per wide node; a wide node comes from a binary inner node (or the root leaf), so
  // there are at most inner + 1 of them. Fresh memory is touched only as far as used
  // (builders/detail/huge_pages.hpp: first-touch faults cost ~20 us each here).
  const size_t max_nodes = tree.nodes.size() / 2 + 1;
  detail::HugeBuffer<Slot> plan = detail::huge_buffer<Slot>(max_nodes * W);
  size_t n_nodes = 1;
  auto new_node = [&] {
    for (int s = 0; s < W; ++s) plan[n_nodes * W + size_t(s)] = {kEmptySlot, 0, false};
    return uint32_t(n_nodes++);
  };
  for (int s = 0; s < W; ++s) plan[size_t(s)] = {kEmptySlot, 0, false};
  uint32_t next_ref = 0;
  auto plan_leaf = [&](Slot& sl, uint32_t b) {
    sl = {b, next_ref, true};
    next_ref += (below[b] + pack - 1) / pack * pack;
  };
  std::vector<uint32_t> stack, slots;
  if (is_leaf_slot(0u)) {
    plan_leaf(plan[0], 0);  // a root leaf: a wide root with that one leaf
  } else {
    stack.push_back(0);  // wide node 0 is binary node 0
    std::vector<uint32_t> binary_of{0};
    while (!stack.empty()) {
      const uint32_t wide = stack.back();
      stack.pop_back();
      slots.clear();
      slots_of(binary_of[wide], slots);
      BVHLAB_CHECK_LE(slots.size(), size_t(W));
      const size_t first_child = stack.size();
      for (size_t s = 0; s < slots.size(); ++s) {
        Slot& sl = plan[size_t(wide) * W + s];
        if (is_leaf_slot(slots[s])) {
          plan_leaf(sl, slots[s]);
        } else {
          const uint32_t idx = new_node();
          binary_of.push_back(slots[s]);
          plan[size_t(wide) * W + s] = {slots[s], idx, false};
          stack.push_back(idx);
        }
      }
      std::reverse(stack.begin() + std::ptrdiff_t(first_child), stack.end());  // first slot first
    }
  }
  BVHLAB_CHECK_LE(n_nodes, max_nodes);
  detail::reserve_huge(out.nodes, n_nodes);
  out.nodes.resize(n_nodes);
  detail::reserve_huge(out.refs, next_ref);
  out.refs.resize(next_ref, kEmptySlot);  // padding stays kEmptySlot
  exec.run([&] {
    par::for_range<size_t>(0, n_nodes, par::kGrainHeavy, [&](const par::Range<size_t>& r) {
      std::vector<uint32_t> walk;
      for (size_t i = r.begin(); i != r.end(); ++i) {
        WideNode<W>& wn = out.nodes[i];
        wn.clear();
        for (int s = 0; s < W; ++s) {
          const Slot& sl = plan[i * W + size_t(s)];
          if (sl.binary == kEmptySlot) continue;
          wn.set_box(s, tree.nodes[sl.binary].bounds);
          wn.child[s] = sl.target;
          if (!sl.leaf) continue;
          wn.count[s] = below[sl.binary];
          // The references under the merged subtree, left to right.
          uint32_t at = sl.target;
          walk.assign(1, sl.binary);
          while (!walk.empty()) {
            const Node& n = tree.nodes[walk.back()];
            walk.pop_back();
            if (n.is_leaf()) {
              std::copy(tree.refs.begin() + n.first, tree.refs.begin() + n.first + n.count, out.refs.begin() + at);
              at += n.count;
            } else {
              walk.push_back(n.first + 1);
              walk.push_back(n.first);
            }
          }
        }
      }
    });
  });
  return out;
}

template <int W>
WideTree<W> collapse_greedy(const Tree& tree, uint32_t pack, Executor& exec) {
  auto slots_of = [&](uint32_t b, std::vector<uint32_t>& slots) {
    const Node& n = tree.nodes[b];
    slots.push_back(n.first);
    slots.push_back(n.first + 1);
    while (slots.size() < size_t(W)) {
      // The inner child of largest area; the first of equal ones.
      size_t best = slots.size();
      double best_area = -1.0;
      for (size_t s = 0; s < slots.size(); ++s) {
        const Node& c = tree.nodes[slots[s]];
        if (c.is_leaf()) continue;
        const double a = c.bounds.area();
        if (a > best_area) { best_area = a; best = s; }
      }
      if (best == slots.size()) break;
      const uint32_t open = slots[best];
      slots[best] = tree.nodes[open].first;
      slots.insert(slots.begin() + std::ptrdiff_t(best) + 1, tree.nodes[open].first + 1);
    }
  };
  return emit<W>(tree, pack, slots_of, [&](uint32_t b) { return tree.nodes[b].is_leaf(); }, exec);
}

// Ylitie et al. 2017, eq. 1-3, with i the number of wide-tree roots binary node n may
// become (1..W): cost(n, 1) = min(leaf, wide node of n's subtree), cost(n, i) = min(
// cost(n, i-1), best split of i roots between n's two children). Areas unnormalized:
// the argmins are the same as with root-normalized ones.
template <int W>
WideTree<W> collapse_sah(const Tree& tree, const CollapseConfig& cfg, Executor& exec) {
  const size_t n_nodes = tree.nodes.size();
  constexpr double kInf = std::numeric_limits<double>::infinity();
  // Every entry is written before it is read (children first), so none is filled.
  detail::HugeBuffer<double> cost = detail::huge_buffer<double>(n_nodes * W);
  detail::HugeBuffer<uint8_t> split = detail::huge_buffer<uint8_t>(n_nodes * W);  // [n*W + i-1], i >= 2: roots to the left child; 0: as i-1
  detail::HugeBuffer<uint8_t> node_split = detail::huge_buffer<uint8_t>(n_nodes);  // a wide node from n: W roots, this many left
  detail::HugeBuffer<uint8_t> leaf = detail::huge_buffer<uint8_t>(n_nodes);        // cost(n, 1) is the leaf
  detail::HugeBuffer<uint64_t> refs = detail::huge_buffer<uint64_t>(n_nodes);
  double dist[W + 1];
  uint8_t arg[W + 1];
  const auto packs = [&](uint64_t n) { return double((n + cfg.pack - 1) / cfg.pack); };
  // A child's index is above its parent's (docs/tree-format.md), so a reverse sweep is
  // bottom-up.
  for (size_t k = n_nodes; k-- > 0;) {
    const Node& n = tree.nodes[k];
    const double area = n.bounds.area();
    double* c = &cost[k * W];
    if (n.is_leaf()) {
      refs[k] = n.count;
      leaf[k] = 1;
      node_split[k] = 0;
      for (int i = 0; i < W; ++i) c[i] = double(cfg.ci) * area * packs(n.count);
      continue;
    }
    const uint32_t l = n.first, r = n.first + 1;
    refs[k] = refs[l] + refs[r];
    const double* cl = &cost[size_t(l) * W];
    const double* cr = &cost[size_t(r) * W];
    for (int i = 2; i <= W; ++i) {
      dist[i] = kInf;
      arg[i] = 1;
      for (int j = 1; j < i; ++j) {
        const double d = cl[j - 1] + cr[i - j - 1];
        if (d < dist[i]) { dist[i] = d; arg[i] = uint8_t(j); }
      }
    }
    const double as_node = double(cfg.ct) * area + dist[W];
    const double as_leaf = refs[k] <= cfg.max_leaf_size ? double(cfg.ci) * area * packs(refs[k]) : kInf;
    leaf[k] = as_leaf <= as_node;
    node_split[k] = arg[W];
    c[0] = std::min(as_leaf, as_node);
    for (int i = 2; i <= W; ++i) {
      const bool better = dist[i] < c[i - 2];
      c[i - 1] = better ? dist[i] : c[i - 2];
      split[k * W + i - 1] = better ? arg[i] : 0;
    }
  }
  // The roots that binary node b gives when it may give at most i of them.
  auto roots = [&](auto&& self, uint32_t b, int i, std::vector<uint32_t>& out) -> void {
    const Node& n = tree.nodes[b];
    if (!n.is_leaf())
      while (i > 1 && split[size_t(b) * W + i - 1] == 0) --i;
    if (i == 1 || n.is_leaf()) {
      out.push_back(b);
      return;
    }
    const int j = split[size_t(b) * W + i - 1];
    self(self, n.first, j, out);
    self(self, n.first + 1, i - j, out);
  };
  auto slots_of = [&](uint32_t b, std::vector<uint32_t>& slots) {
    const Node& n = tree.nodes[b];
    const int j = node_split[b];
    roots(roots, n.first, j, slots);
    roots(roots, n.first + 1, W - j, slots);
  };
  return emit<W>(tree, cfg.pack, slots_of, [&](uint32_t b) { return leaf[b] != 0; }, exec);
}

}  // namespace

template <int W>
WideTree<W> collapse_wide(const Tree& tree, const CollapseConfig& cfg, Executor& exec) {
  return cfg.collapse == Collapse::Greedy ? collapse_greedy<W>(tree, cfg.pack, exec) : collapse_sah<W>(tree, cfg, exec);
}
template WideTree<4> collapse_wide<4>(const Tree&, const CollapseConfig&, Executor&);
template WideTree<8> collapse_wide<8>(const Tree&, const CollapseConfig&, Executor&);

template <int W>
WideTree<W> collapse_wide(const Tree& tree, const CollapseConfig& cfg) {
  Executor exec(1);
  return collapse_wide<W>(tree, cfg, exec);
}
template WideTree<4> collapse_wide<4>(const Tree&, const CollapseConfig&);
template WideTree<8> collapse_wide<8>(const Tree&, const CollapseConfig&);

namespace {

// bvh4 and bvh8: the same keys, W the width.
template <int W>
LayoutEntry collapse_entry(const char* name, const char* summary) {
  return layout_entry<CollapseConfig>(
      name, uint32_t(W), summary, collapse_params(true),
      [](const Tree& tree, const Scene&, const CollapseConfig& cfg, Executor& exec) -> AnyWideTree {
        return collapse_wide<W>(tree, cfg, exec);
      },
      [](const CollapseConfig& cfg) { return std::string(to_string(cfg.collapse)); });
}

BVHLAB_REGISTER_LAYOUT(collapse_entry<4>("bvh4", "4 children per node, child boxes as structure of arrays (SSE kernel)"));
BVHLAB_REGISTER_LAYOUT(
    collapse_entry<8>("bvh8", "8 children per node, child boxes as structure of arrays (AVX2 / AVX-512 kernels)"));

}  // namespace

}  // namespace bvhlab
