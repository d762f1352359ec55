// LBVH: linear BVH from Morton codes.
//
// Method (Lauterbach et al. 2009, "Fast BVH construction on GPUs"; Karras 2012,
// "Maximizing parallelism in the construction of BVHs, octrees, and k-d trees", HPG):
// quantize each triangle centroid on a 2^k grid over the centroid box, interleave the
// bits into a Morton code, radix-sort the (code, index) pairs, and build the binary
// radix tree of the sorted codes: a range of codes splits where its highest differing
// bit flips. A range of identical codes (triangles in one grid cell) splits at its
// middle, as Karras does by appending the index to the code. Boxes, SAH costs and
// subtree sizes are computed bottom-up on the way back from the (parallel) recursion,
// and subtrees are collapsed into leaves where the SAH prefers it (`collapse=sah`):
// a subtree with count <= max_leaf_size becomes a leaf when ci*count*SA <= its SAH
// cost ct*SA + C(left) + C(right). The final layout is written top-down in parallel
// into positions fixed by the subtree sizes, so the tree bytes never depend on the
// thread count; leaves reference contiguous runs of the sorted order.
//
// When to choose it: the fastest builder here (a sort and two linear passes), for
// dynamic scenes rebuilt every frame or when the ray budget is small. Its splits
// ignore the SAH, so its trees cost more per ray than binned or sweep SAH (typically
// +20-60% SAH over binned_sah, docs/builders.md); follow it with `+treelet` (Karras & Aila 2013) to recover most of
// that for a fraction of a SAH build's time.
#include <tbb/parallel_for.h>
#include <tbb/parallel_invoke.h>

#include <algorithm>
#include <bit>
#include <limits>
#include <memory>

#include "builders/lbvh.hpp"
#include "core/parallel.hpp"
#include "builders/detail/sah_split.hpp"
#include "builders/detail/huge_pages.hpp"
#include "builders/detail/morton.hpp"
#include "builders/detail/pod_box.hpp"
#include "builders/detail/radix_sort.hpp"
#include "builders/detail/triangle_split.hpp"
#include "core/error.hpp"

namespace bvhlab {
namespace {

// Subtrees smaller than this are built by one task: below it the split search and
// the box merges are cheaper than spawning.
constexpr uint32_t kParallelGrain = par::kSubtreeGrain;

// Scratch arrays and their boxes: detail/pod_box.hpp.
using detail::Buffer;
using detail::PodBox;

// The split gaps of an inner node's children (meaningful for a child range of more
// than one primitive). A plain struct, not std::pair, whose constructor would fill.
struct ChildGaps {
  uint32_t left, right;
};

class LbvhBuilder {
 public:
  // `grid`: the Morton grid to code on; by default the one over in's centroid box.
  LbvhBuilder(const BuildInput& in, const CommonConfig& common, const LbvhConfig& cfg,
              const detail::MortonGrid* grid = nullptr)
      : in_(in), common_(common), cfg_(cfg), grid_(grid) {}

  void build(Tree& tree) {
    tree.nodes.clear();
    tree.refs.clear();
    tree.spatial_splits = false;
    const uint32_t n = in_.size();
    if (n == 0) return;
    // Node ids are gaps between sorted primitives (< n - 1); one bit is left over
    // for nothing, but the tree format's u32 counts bound n anyway.
    BVHLAB_CHECK_LT(uint64_t(n), uint64_t(std::numeric_limits<uint32_t>::max()));

    sort_by_morton();

    inner_box_ = detail::huge_buffer<PodBox>(n - 1);
    inner_nodes_ = detail::huge_buffer<uint32_t>(n - 1);
    inner_split_ = detail::huge_buffer<ChildGaps>(n - 1);

    const Sub root = build_range(0, n - 1);

    detail::reserve_huge(tree.nodes, root.nodes);
    detail::reserve_huge(tree.refs, n);
    tree.nodes.resize(root.nodes);
    tree.refs.resize(n);
    par::for_range<uint32_t>(0, n, par::kGrainElements, [&](const par::Range<uint32_t>& r) {
      for (uint32_t k = r.begin(); k != r.end(); ++k) tree.refs[k] = in_.ids[order_[k]];
    });
    emit(tree.nodes, 0, n - 1, root.split, 0, 1);
  }

 private:
  struct Sub {
    Aabb box;
    double cost = 0.0;
    uint32_t nodes = 1;  // nodes of the emitted (collapsed) subtree
    uint32_t split = 0;  // gap id when the range has more than one primitive
  };

  // Sorts by Morton code into codes_ and order_, and gathers the boxes into that order
  // (leaf_box_) in the same pass: the recursion and the emission then read them in
  // order instead of taking a cache miss per leaf each (half of their time on the
  // 1.4M mesh, measured).
  void sort_by_morton() {
    const uint32_t n = in_.size();
    const detail::MortonGrid grid =
        grid_ ? *grid_ : detail::MortonGrid(detail::centroid_bounds(in_.centroids), cfg_.bits);
    codes_ = detail::huge_buffer<uint64_t>(n);
    order_ = detail::huge_buffer<uint32_t>(n);
    leaf_box_ = detail::huge_buffer<PodBox>(n);
    detail::sort_by_morton(in_.centroids, grid, cfg_.bits, order_.get(), codes_.get(),
                           [&](uint32_t k) { leaf_box_[k] = PodBox::of(in_.bounds[order_[k]]); });
  }

  // The gap g (left = [a, g], right = [g+1, b]) where the highest differing bit of
  // the range flips; the middle for a run of equal codes.
  uint32_t find_split(uint32_t a, uint32_t b) const {
    const uint64_t diff = codes_[a] ^ codes_[b];
    if (diff == 0) return a + (b - a) / 2;
    const int bit = 63 - std::countl_zero(diff);
    // Inside the range every bit above `bit` is shared, so `bit` is 0 then 1.
    const uint64_t* first_one =
        std::partition_point(codes_.get() + a + 1, codes_.get() + b + 1, [bit](uint64_t c) { return ((c >> bit) & 1) == 0; });
    return uint32_t(first_one - codes_.get()) - 1;
  }

  Sub build_range(uint32_t a, uint32_t b) {
    Sub s;
    if (a == b) {
      s.box = leaf_box_[a].aabb();
      s.cost = double(common_.ci) * s.box.area();
      return s;
    }
    const uint32_t g = find_split(a, b);
    Sub l, r;
    if (b - a + 1 > kParallelGrain) {
      par::invoke([&] { l = build_range(a, g); }, [&] { r = build_range(g + 1, b); });
    } else {
      l = build_range(a, g);
      r = build_range(g + 1, b);
    }
    s.split = g;
    s.box = merge(l.box, r.box);
    const uint32_t count = b - a + 1;
    const double area = s.box.area();
    const double inner = double(common_.ct) * area + l.cost + r.cost;
    const double leaf = detail::sah_leaf_cost(common_, area, count);
    // The leaf-or-split rule of the top-down builders; collapse=none keeps only the
    // leaves min_leaf_size forces.
    if (cfg_.collapse_sah ? detail::sah_make_leaf(common_, count, true, leaf, inner) : count <= common_.min_leaf_size) {
      s.cost = leaf;
      s.nodes = 1;
    } else {
      s.cost = inner;
      s.nodes = 1 + l.nodes + r.nodes;
    }
    inner_box_[g] = PodBox::of(s.box);
    inner_nodes_[g] = s.nodes;
    inner_split_[g] = {a == g ? 0u : l.split, g + 1 == b ? 0u : r.split};
    return s;
  }

  uint32_t subtree_nodes(uint32_t a, uint32_t b, uint32_t g) const { return a == b ? 1 : inner_nodes_[g]; }

  // Writes the subtree of range [a, b] (gap g) at `pos`; its descendants go to the
  // block starting at `region`: children at region and region+1, then the left
  // child's descendants, then the right child's.
  void emit(NodeArray& out, uint32_t a, uint32_t b, uint32_t g, uint32_t pos, uint32_t region) const {
    Node& node = out[pos];
    if (a == b || inner_nodes_[g] == 1) {
      node.bounds = a == b ? leaf_box_[a].aabb() : inner_box_[g].aabb();
      node.first = a;
      node.count = b - a + 1;
      return;
    }
    node.bounds = inner_box_[g].aabb();
    node.first = region;
    node.count = 0;
    const auto [lg, rg] = inner_split_[g];
    const uint32_t right_region = region + 2 + (subtree_nodes(a, g, lg) - 1);
    if (b - a + 1 > kParallelGrain) {
      par::invoke([&] { emit(out, a, g, lg, region, region + 2); },
                           [&] { emit(out, g + 1, b, rg, region + 1, right_region); });
    } else {
      emit(out, a, g, lg, region, region + 2);
      emit(out, g + 1, b, rg, region + 1, right_region);
    }
  }

  const BuildInput& in_;
  const CommonConfig& common_;
  LbvhConfig cfg_;
  const detail::MortonGrid* grid_;
  Buffer<uint64_t> codes_;  // sorted Morton codes
  Buffer<uint32_t> order_;  // order_[k]: input index of the k-th sorted primitive
  Buffer<PodBox> leaf_box_;  // leaf_box_[k]: box of the k-th sorted primitive
  // Per inner node, indexed by its split gap (every gap splits exactly one node).
  Buffer<PodBox> inner_box_;
  Buffer<uint32_t> inner_nodes_;
  Buffer<ChildGaps> inner_split_;
};

}  // namespace

Tree build_lbvh(const BuildInput& in, const LbvhConfig& cfg, Executor& exec) {
  Tree tree;
  exec.run([&] {
    // Writes scene ids directly (in parallel), so no map_refs_to_ids afterwards.
    if (cfg.split <= 0.f) {
      LbvhBuilder(in, cfg.common, cfg).build(tree);
      return;
    }
    BVHLAB_CHECK(in.scene != nullptr);  // the fragments are cut from the triangles themselves
    // Fragments are coded on the grid their cuts followed, so they land on the
    // sides of the very planes the hierarchy splits at.
    const detail::MortonGrid grid = detail::split_grid(in, cfg.bits);
    const detail::SplitInput split = detail::split_triangles(*in.scene, in, cfg.split, grid);
    LbvhBuilder(split.input, cfg.common, cfg, &grid).build(tree);
    tree.spatial_splits = split.fragments > 0;
  });
  return tree;
}

namespace {

BVHLAB_REGISTER(builder_entry<LbvhConfig>(
    "lbvh",
    "Morton-code LBVH (Lauterbach et al. 2009; Karras 2012) with SAH leaf collapse: fastest build, "
    "+20-60% SAH over binned_sah; add +treelet to recover most of it. bits=30 by default: 63 gained 0.05% SAH on a 1.4M mesh "
    "for 20% more time; use it for scenes spanning huge scale ranges",
    {
        choice_param(&LbvhConfig::bits, "bits", {{"30", detail::MortonBits::k30}, {"63", detail::MortonBits::k63}},
                     "Morton code length: 10 or 21 bits per axis"),
        choice_param(&LbvhConfig::collapse_sah, "collapse", {{"sah", true}, {"none", false}},
                     "sah: merge subtrees into leaves where SAH prefers (<= max_leaf_size); none: split down to "
                     "min_leaf_size triangles"),
        number_param(&LbvhConfig::split, "split", 0.f, 1.f,
                     "triangle splitting before the build (Karras & Aila 2013): at most this fraction of extra "
                     "references, cut along the Morton grid's planes; 0: none, 0.3: the paper's. Lowers EPO; lowers "
                     "SAH on closed meshes, raises it with large polygons (docs/builders.md)"),
    },
    [](const BuildContext& ctx, const LbvhConfig& cfg) { return build_lbvh(ctx.input, cfg, ctx.exec); }));

}  // namespace
}  // namespace bvhlab
