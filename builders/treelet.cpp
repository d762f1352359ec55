// Treelet restructuring: an optimization pass over any binary BVH.
//
// Method (Karras & Aila 2013, "Fast parallel construction of high-quality bounding
// volume hierarchies", HPG). A treelet is a node R plus a few of its descendants: start
// from R's two children and repeatedly expand the treelet leaf with the largest
// surface area until there are `size` leaves. Among all binary trees over those
// leaves, dynamic programming over subsets picks the one of least SAH:
//   C(S) = min( ct*A(S) + min_{P subset S} [C(P) + C(S\P)],   ci*A(S)*N(S) )
// where the second term (S as one leaf) exists only while N(S) <= max_leaf_size and
// is forced while N(S) <= min_leaf_size. Every subset is visited once, every
// partition once (the lowest leaf is kept on the left side, the (q - 1) & rest
// enumeration of the paper's section 4), so a treelet of n leaves costs about 3^n/2
// steps: 1.1k for n=7, 30k for n=10. As in the paper, the areas of all 2^n unions
// come first, in one vectorized pass; the DP loop then keeps only the minimum cost,
// and the few partitions the rebuilt treelet needs are searched again afterwards.
// (The paper calls the inner cost C_i and the triangle cost C_t; here, as in SPEC, ct
// is the inner node and ci the triangle; the leaf collapse is the paper's
// C(n) = min(C_i*A(n) + C(left) + C(right), C_t*A(n)*N(n)) in that mapping.) C of a treelet leaf is the SAH of its subtree with leaf collapse, so
// the optimized tree is judged as it will be after the final collapse.
//
// Schedule: nodes are processed bottom-up, a node only after its whole subtree, and a
// node is a treelet root only when its subtree holds at least gamma triangles (the
// paper's gamma: tiny subtrees gain nothing and dominate the count). Gamma starts at
// `size` and doubles every round (`schedule=double`, the default: later rounds mostly
// improve the upper levels, and cost little), or stays at `size` (`schedule=fixed`,
// the paper's). The paper runs treelets in parallel bottom-up with atomic counters,
// which makes the order depend on timing; here subtrees of at most kTaskTris
// triangles are one task each (reverse preorder inside), and the few nodes above them
// go level by level, deepest first. Treelets in disjoint subtrees touch disjoint
// nodes and write fixed slots (a treelet reuses its own inner node ids), so the
// result is the same bytes for any thread count. A treelet is replaced only when its
// cost strictly drops; a final SAH-driven leaf collapse bounded by
// max_leaf_size and a depth-first relayout (children adjacent, after their parent)
// follow. As a last guard the pass keeps its input whenever the SAH metric (which sums
// in another order) would not be lower or equal, so it never increases the SAH.
//
// Leaves of the input stay whole (treelet leaves are never split), so a tree of
// single-triangle leaves (`lbvh:collapse=none`) gives it the most room. Spatial-split
// trees are handled alike; their references are kept as they are.
//
// When to choose it: after lbvh, to recover most of the gap to a SAH build for a
// fraction of its time (cgal:refined_elephant@subdiv=2: lbvh 1.22x embree_medium's
// SAH, lbvh+treelet 1.05x; on sponza lbvh+treelet beats embree_medium); after a SAH
// builder it still removes 0.5-1%. More iterations or a larger size trade build time
// for quality, with quickly diminishing returns (docs/builders.md).
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <bit>
#include <limits>

#include "builders/treelet.hpp"
#include "core/parallel.hpp"
#include "builders/detail/sah_split.hpp"
#include "builders/detail/huge_pages.hpp"
#include "builders/detail/linked_tree.hpp"
#include "core/error.hpp"
#include "core/tree_walk.hpp"
#include "metrics/sah.hpp"

namespace bvhlab {
namespace {

// Whether a nonempty leaf set is a single leaf. Not std::has_single_bit: without
// -mpopcnt (the portable release flags) that is a libgcc call, 4% of the pass.
inline bool one_leaf(uint32_t set) { return (set & (set - 1)) == 0; }

constexpr uint32_t kNone = detail::kNoNode;
// Improvements below this relative amount are rounding, not a better tree; skipping
// them avoids rewriting equivalent treelets round after round.
constexpr double kMinGain = 1e-9;

// Subtrees of at most this many triangles are one task of a round (processed in
// reverse preorder by one thread); above it, nodes go level by level. A count, not a
// thread count, so the schedule is the same on every machine.
constexpr uint32_t kTaskTris = par::kSubtreeGrain;

// Per subset of a treelet's leaves (bit j = leaf j). Boxes are structure-of-arrays so
// that the passes filling all subsets at once vectorize.
struct Scratch {
  static constexpr uint32_t kSets = 1u << kMaxTreeletSize;
  alignas(64) float lo[3][kSets];
  alignas(64) float hi[3][kSets];
  alignas(64) double area[kSets];
  alignas(64) double cost[kSets];
  alignas(64) uint32_t tris[kSets];
  std::vector<uint32_t> order;  // a task's treelet roots, in preorder

  Aabb box(uint32_t set) const {
    return {{lo[0][set], lo[1][set], lo[2][set]}, {hi[0][set], hi[1][set], hi[2][set]}};
  }
};

// The least C(P) + C(S\P) over the unordered partitions of `set` (two or more leaves),
// each once: the lowest leaf `low` stays on the side P = low | q, q running over the
// proper subsets of the rest with the (q - 1) & rest step. Only the value: keeping the
// argmin too costs a compare-and-branch per partition, which mispredicts often and
// was most of the pass; the few partitions the final tree needs are found again by
// best_partition(). Two running minima halve the dependency chain; a minimum does not
// depend on the order it is taken in, so the value is that of a single sweep.
inline double best_split_cost(const double* cost, uint32_t set) {
  const uint32_t low = set & (0u - set);
  const uint32_t rest = set ^ low;
  // 2^|rest| - 1 partitions: the first alone, then an even number in pairs.
  uint32_t q = (rest - 1) & rest;
  double b0 = cost[low | q] + cost[rest ^ q];
  double b1 = b0;
  while (q != 0) {
    const uint32_t q1 = (q - 1) & rest;
    const uint32_t q2 = (q1 - 1) & rest;
    b0 = std::min(b0, cost[low | q1] + cost[rest ^ q1]);
    b1 = std::min(b1, cost[low | q2] + cost[rest ^ q2]);
    q = q2;
  }
  return std::min(b0, b1);
}

// The P of the first partition in best_split_cost's order whose cost is strictly
// below all before it: the same choice a single compare-and-keep sweep makes.
inline uint32_t best_partition(const double* cost, uint32_t set) {
  const uint32_t low = set & (0u - set);
  const uint32_t rest = set ^ low;
  double best = std::numeric_limits<double>::infinity();
  uint32_t best_p = low;
  uint32_t q = rest;
  do {
    q = (q - 1) & rest;
    const double c = cost[low | q] + cost[rest ^ q];
    if (c < best) {
      best = c;
      best_p = low | q;
    }
  } while (q != 0);
  return best_p;
}

class TreeletOptimizer {
 public:
  TreeletOptimizer(const Tree& tree, const CommonConfig& common, const TreeletConfig& cfg)
      : in_(tree), common_(common), cfg_(cfg) {}

  Tree run() {
    load();
    for (uint32_t it = 0; it < cfg_.iterations; ++it) round(uint64_t(cfg_.size) << (cfg_.fixed_gamma ? 0 : it));
    return emit();
  }

 private:
  bool is_leaf(uint32_t w) const { return left_[w] == kNone; }

  // SAH of a node given its children's (collapsed) cost, choosing a leaf where the
  // SAH prefers it and the leaf bounds allow it.
  // The leaf-or-split rule of the top-down builders (detail/sah_split.hpp).
  double node_cost(double area, uint32_t tris, double children) const {
    return detail::sah_collapsed_cost(common_, area, tris, children);
  }

  bool collapses(uint32_t w) const {
    return !is_leaf(w) && detail::sah_collapses(common_, box_[w].area(), tris_[w], cost_[left_[w]] + cost_[right_[w]]);
  }

  // The tightened inner boxes make a treelet root's box the union of its treelet
  // leaves, so restructuring never changes a box its ancestors contain.
  void load() {
    const uint32_t m = static_cast<uint32_t>(in_.nodes.size());
    detail::reserve_huge(tris_, m);
    detail::reserve_huge(cost_, m);
    tris_.assign(m, 0);
    cost_.assign(m, 0.0);
    detail::load_links(in_, box_, left_, right_, [&](uint32_t i) {
      const Node& n = in_.nodes[i];
      if (n.is_leaf()) {
        tris_[i] = n.count;
        cost_[i] = double(common_.ci) * n.bounds.area() * n.count;
        return;
      }
      tris_[i] = tris_[n.first] + tris_[n.first + 1];
      cost_[i] = node_cost(box_[i].area(), tris_[i], cost_[n.first] + cost_[n.first + 1]);
    });
  }

  bool is_root_candidate(uint32_t w, uint64_t gamma) const { return !is_leaf(w) && tris_[w] >= gamma; }

  // One bottom-up round: every inner node of >= gamma triangles is a treelet root, and
  // is processed after every treelet root below it, so it sees its subtree already
  // optimized. Small subtrees are whole tasks; the nodes above them go level by level,
  // deepest first. Treelets in disjoint subtrees touch disjoint nodes and a treelet
  // reuses its own node ids, so no result depends on which thread ran what.
  void round(uint64_t gamma) {
    if (!is_root_candidate(0, gamma)) return;
    std::vector<uint32_t> tasks;
    std::vector<std::vector<uint32_t>> levels;
    std::vector<uint32_t> level;
    (tris_[0] > kTaskTris ? level : tasks).push_back(0);
    while (!level.empty()) {
      std::vector<uint32_t> next;
      for (uint32_t w : level)
        for (uint32_t c : {left_[w], right_[w]})
          if (is_root_candidate(c, gamma)) (tris_[c] > kTaskTris ? next : tasks).push_back(c);
      levels.push_back(std::move(level));
      level = std::move(next);
    }
    par::for_range<size_t>(0, tasks.size(), par::kGrainOne, [&](const par::Range<size_t>& r) {
      Scratch& s = scratch_.local();
      for (size_t i = r.begin(); i != r.end(); ++i) optimize_subtree(tasks[i], gamma, s);
    });
    for (size_t d = levels.size(); d-- > 0;) {
      const std::vector<uint32_t>& nodes = levels[d];
      par::for_range<size_t>(0, nodes.size(), 4, [&](const par::Range<size_t>& r) {
        Scratch& s = scratch_.local();
        for (size_t i = r.begin(); i != r.end(); ++i) optimize(nodes[i], s);
      });
    }
  }

  // Reverse preorder is an order in which every node comes after its descendants. The
  // list is taken before any treelet changes the subtree, as the level lists are.
  void optimize_subtree(uint32_t top, uint64_t gamma, Scratch& s) {
    s.order.clear();
    s.order.push_back(top);
    for (size_t i = 0; i < s.order.size(); ++i) {
      const uint32_t w = s.order[i];
      for (uint32_t c : {left_[w], right_[w]})
        if (is_root_candidate(c, gamma)) s.order.push_back(c);
    }
    for (size_t i = s.order.size(); i-- > 0;) optimize(s.order[i], s);
  }

  void optimize(uint32_t root, Scratch& s) {
    // Descendants may have changed since load(); refresh this node's cost first
    // (its children are fresh: processed earlier this round, or untouched).
    cost_[root] = node_cost(box_[root].area(), tris_[root], cost_[left_[root]] + cost_[right_[root]]);

    std::array<uint32_t, kMaxTreeletSize> leaves;
    std::array<uint32_t, kMaxTreeletSize> inner;
    uint32_t k = 2, ni = 1;
    leaves[0] = left_[root];
    leaves[1] = right_[root];
    inner[0] = root;
    while (k < cfg_.size) {
      uint32_t best = kNone;
      double best_area = -1.0;
      for (uint32_t j = 0; j < k; ++j) {
        if (is_leaf(leaves[j])) continue;
        const double a = box_[leaves[j]].area();
        if (a > best_area) { best_area = a; best = j; }
      }
      if (best == kNone) break;
      const uint32_t x = leaves[best];
      inner[ni++] = x;
      leaves[best] = left_[x];
      leaves[k++] = right_[x];
    }
    if (k < 3) return;  // two leaves have one topology only

    const uint32_t full = (1u << k) - 1;
    // The paper's first step: box, area and triangle count of every subset before the
    // DP. A set in [2^j, 2^(j+1)) is leaf j plus a set below 2^j, so each j is one
    // streaming loop over contiguous arrays (vectorized), not a chain of box merges.
    s.tris[0] = 0;
    for (int a = 0; a < 3; ++a) {
      s.lo[a][0] = std::numeric_limits<float>::infinity();
      s.hi[a][0] = -std::numeric_limits<float>::infinity();
    }
    for (uint32_t j = 0; j < k; ++j) {
      const uint32_t base = 1u << j;
      const Aabb& b = box_[leaves[j]];
      const uint32_t t = tris_[leaves[j]];
      for (int a = 0; a < 3; ++a) {
        const float l = b.min[a], h = b.max[a];
        float* lo = s.lo[a];
        float* hi = s.hi[a];
        for (uint32_t i = 0; i < base; ++i) {
          lo[base + i] = std::min(lo[i], l);
          hi[base + i] = std::max(hi[i], h);
        }
      }
      for (uint32_t i = 0; i < base; ++i) s.tris[base + i] = s.tris[i] + t;
      s.cost[base] = cost_[leaves[j]];
    }
    // Aabb::area() of each set, in the same double arithmetic.
    for (uint32_t set = 1; set <= full; ++set) {
      const float* lo[3] = {s.lo[0], s.lo[1], s.lo[2]};
      const float* hi[3] = {s.hi[0], s.hi[1], s.hi[2]};
      const bool nonempty = lo[0][set] <= hi[0][set] && lo[1][set] <= hi[1][set] && lo[2][set] <= hi[2][set];
      s.area[set] = nonempty ? surface_area(double(hi[0][set]) - lo[0][set], double(hi[1][set]) - lo[1][set],
                                            double(hi[2][set]) - lo[2][set])
                             : 0.0;
    }
    // Subsets in increasing order: every proper subset of a set is a smaller number.
    for (uint32_t set = 3; set <= full; ++set) {
      if (one_leaf(set)) continue;  // a single leaf
      s.cost[set] = node_cost(s.area[set], s.tris[set], best_split_cost(s.cost, set));
    }
    if (!(s.cost[full] < cost_[root] * (1.0 - kMinGain))) return;

    // Rebuild the treelet from the best partitions, reusing its own inner node ids.
    uint32_t next_slot = 1;
    auto place = [&](auto&& self, uint32_t set, uint32_t node) -> void {
      box_[node] = s.box(set);
      tris_[node] = s.tris[set];
      cost_[node] = s.cost[set];
      const uint32_t p = best_partition(s.cost, set);
      const uint32_t sub[2] = {p, set ^ p};
      uint32_t child[2];
      for (int j = 0; j < 2; ++j)
        child[j] = one_leaf(sub[j]) ? leaves[std::countr_zero(sub[j])] : inner[next_slot++];
      left_[node] = child[0];
      right_[node] = child[1];
      for (int j = 0; j < 2; ++j)
        if (!one_leaf(sub[j])) self(self, sub[j], child[j]);
    };
    place(place, full, root);
    BVHLAB_CHECK_EQ(next_slot, ni);
  }

  // Final collapse and depth-first relayout.
  Tree emit() const {
    return detail::emit_links(in_, 0u, box_, left_, right_, [&](uint32_t w) { return collapses(w); });
  }

  const Tree& in_;
  const CommonConfig& common_;
  TreeletConfig cfg_;
  // The working tree, indexed by the input's node ids; leaves keep their input node.
  std::vector<Aabb> box_;
  std::vector<uint32_t> left_, right_;  // kNone for leaves
  std::vector<uint32_t> tris_;          // references in the subtree
  std::vector<double> cost_;            // SAH of the subtree after collapse, unnormalized
  tbb::enumerable_thread_specific<Scratch> scratch_;
};

}  // namespace

void treelet_pass(Tree& tree, const CommonConfig& common, const TreeletConfig& cfg, Executor& exec) {
  if (tree.nodes.size() < 3) return;  // a single leaf: nothing to restructure
  exec.run([&] { detail::keep_if_not_worse(tree, TreeletOptimizer(tree, common, cfg).run(), common); });
}

namespace {

BVHLAB_REGISTER(pass_entry<TreeletConfig>(
    "treelet",
    "Treelet restructuring (Karras & Aila 2013): optimal SAH topology of size-leaf treelets by subset DP, "
    "bottom-up, then SAH leaf collapse; never raises SAH. After lbvh it recovers most of a SAH build's quality",
    {
        integer_param(&TreeletConfig::size, "size", 3u, kMaxTreeletSize, "leaves per treelet; cost grows as 3^size"),
        integer_param(&TreeletConfig::iterations, "iterations", 0u, 20u,
                      "rounds; treelet roots need >= gamma triangles; 0: only the leaf collapse"),
        choice_param(&TreeletConfig::fixed_gamma, "schedule", {{"double", false}, {"fixed", true}},
                     "gamma per round: double: size*2^round (the later rounds cost little); fixed: size every round "
                     "(the paper's)"),
    },
    [](Tree& tree, const BuildContext& ctx, const TreeletConfig& cfg) { treelet_pass(tree, ctx.common, cfg, ctx.exec); }));

}  // namespace
}  // namespace bvhlab
