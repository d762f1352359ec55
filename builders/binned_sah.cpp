// Binned SAH: the standard fast, good-quality builder.
//
// Method (Wald 2007, "On fast construction of SAH-based bounding volume hierarchies",
// IEEE RT'07): at each node, project the triangle centroids into `bins` equal slots per
// axis of the node's centroid box, accumulate a box and a count per bin, and evaluate
// the SAH (MacDonald & Booth 1990) only at the bin boundaries:
//   ct * SA(node) + ci * (SA(L) * nL + SA(R) * nR)
// A node becomes a leaf when that is no cheaper than ci * n * SA(node) and n <=
// max_leaf_size, or when n <= min_leaf_size. When no axis has extent (all centroids
// coincide) and n > max_leaf_size it splits at the object middle.
//
// Bins per node: `bins` (32 by default, as Embree) for big nodes, 8 + n/16 for small
// ones: clearing and sweeping the bins is what a small node costs, and a few
// primitives fill few bins. Nodes of at most 12 primitives take the exact split over
// every boundary of their centroid order (the full sweep), which is cheaper than bins
// at that size and never worse. Measured on cgal:refined_elephant@subdiv=2, 2 threads:
// 16 bins everywhere gave SAH 33.32 (1.002x Embree MEDIUM's); 32 bins everywhere 33.02
// at the same time; this rule 33.09 in ~20% less time.
//
// Implementation: primitives are 32-byte records (box + index), partitioned in place,
// so every pass reads memory sequentially; the box work is 4-wide SSE. Top levels bin in
// parallel over fixed chunks of primitives whose partial bins are merged in chunk order;
// below that, subtrees run as separate tasks (detail/top_down.hpp). Every split point
// is a function of the primitive counts, never of the thread count, so threads=1,2,8
// give the same tree bytes.
//
// When to choose it: the default. Near-sweep quality (within ~1% SAH of sweep_sah)
// at a fraction of the cost; 8-32 bins is the useful range (Wald 2007), more
// bins build slower for little gain. Use sweep_sah for the last percent, lbvh when
// build time dominates, embree_high when a scene has long thin triangles.
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cstring>
#include <limits>
#include <memory>
#include <type_traits>

#include "builders/binned_sah.hpp"
#include "core/parallel.hpp"
#include "builders/detail/binning.hpp"
#include "builders/detail/exact_split.hpp"
#include "builders/detail/huge_pages.hpp"
#include "builders/detail/sah_split.hpp"
#include "builders/detail/top_down.hpp"
#include "core/error.hpp"

namespace bvhlab {
namespace {

using namespace detail;  // the box and bin records of builders/detail/binning.hpp

constexpr uint32_t kMaxBins = kMaxBinnedSahBins;
static_assert(kMaxBins <= kMaxBinCount);

class BinnedSplitter {
 public:
  struct Item {
    uint32_t begin = 0, end = 0;
    Aabb bounds;   // of the triangles
    Aabb cbounds;  // of their centroids (as centroid4 computes them)
    // Where [begin, end) lives: the spare array, after a parallel partition wrote it
    // there. Only nodes of >= kParallelBinMin primitives ever do; smaller ones are
    // always in the main array, where leaves are read from.
    bool in_spare = false;
  };

  // `spare`: an array as long as `prims` for the out-of-place parallel partition.
  BinnedSplitter(PrimRef* prims, PrimRef* spare, const CommonConfig& common, uint32_t bins)
      : prims_(prims), spare_(spare), common_(common), bins_(bins) {}

  bool split(const Item& node, Item& left, Item& right) const {
    const uint32_t n = node.end - node.begin;
    if (n <= 1 || n <= common_.min_leaf_size) return false;
    if (n <= kExactMax) return split_exact(node, left, right);
    BVHLAB_CHECK(!node.in_spare || n >= kParallelBinMin);  // so no leaf is ever in the spare array
    const uint32_t nb = bins_for(bins_, n);
    const BinMap map(node.cbounds, nb);
    if (!map.any_axis()) {
      if (n <= common_.max_leaf_size) return false;
      split_middle(node, left, right);
      return true;
    }

    BinSet bins;  // ~28 KB of stack, not initialised: bin() clears the `nb` it uses
    bin(node, map, bins);

    const double area = node.bounds.area();
    const detail::ObjectSplit os = detail::best_object_split(bins, map, nb, area, common_);
    if (os.axis < 0) {  // cannot happen with an axis of extent, but stay total
      if (n <= common_.max_leaf_size) return false;
      split_middle(node, left, right);
      return true;
    }
    if (detail::sah_make_leaf(common_, n, true, detail::sah_leaf_cost(common_, area, n), os.cost)) return false;
    const int best_axis = os.axis;
    const uint32_t best_bin = os.bin, nl = os.nl;
    const Box4 lbox = os.lbox, rbox = os.rbox;
    Aabb lcb, rcb;
    if (n >= kParallelBinMin) {
      const uint32_t mid = parallel_partition(node, map, best_axis, static_cast<int32_t>(best_bin), lcb, rcb);
      BVHLAB_CHECK_EQ(mid - node.begin, nl);
      left = {node.begin, mid, lbox.aabb(), lcb, !node.in_spare};
      right = {mid, node.end, rbox.aabb(), rcb, !node.in_spare};
      return_small_children(left, right);
      return true;
    }
    const uint32_t mid = partition(node, map, best_axis, static_cast<int32_t>(best_bin), lcb, rcb);
    BVHLAB_CHECK_EQ(mid - node.begin, nl);
    left = {node.begin, mid, lbox.aabb(), lcb, false};
    right = {mid, node.end, rbox.aabb(), rcb, false};
    return true;
  }

 private:
  const PrimRef* data(const Item& node) const { return node.in_spare ? spare_ : prims_; }

  void bin(const Item& node, const BinMap& map, BinSet& out) const {
    const uint32_t n = node.end - node.begin;
    const PrimRef* src = data(node);
    const uint32_t nb = map.last + 1;
    out.clear(nb);
    if (n < kParallelBinMin) {
      out.add(src, node.begin, node.end, map);
      return;
    }
    const uint32_t chunks = bin_chunks(n);
    std::unique_ptr<BinSet[]> partial(new BinSet[chunks]);  // default-init: no zero fill
    par::for_range<uint32_t>(0, chunks, par::kGrainOne, [&](const par::Range<uint32_t>& r) {
      for (uint32_t c = r.begin(); c != r.end(); ++c) {
        const uint32_t b = node.begin + c * kBinChunk;
        partial[c].clear(nb);
        partial[c].add(src, b, std::min(node.end, b + kBinChunk), map);
      }
    });
    for (uint32_t c = 0; c < chunks; ++c) out.merge(partial[c], nb);
  }

  uint32_t partition(const Item& node, const BinMap& map, int axis, int32_t split_bin, Aabb& lcb, Aabb& rcb) const {
    return partition_in_place(prims_, node.begin, node.end, map, axis, split_bin, lcb, rcb);
  }

  // Stable and out of place, for big nodes: every chunk of kBinChunk primitives counts
  // its left side, a prefix sum over the chunks gives each chunk its two write
  // positions, and the chunks scatter into the other array in parallel. Chunks start
  // at fixed offsets from node.begin and their centroid boxes are merged in chunk
  // order, so the result is the same for any thread count (a serial in-place
  // partition of the root alone was the longest single-threaded step of the build).
  uint32_t parallel_partition(const Item& node, const BinMap& map, int axis, int32_t split_bin, Aabb& lcb,
                              Aabb& rcb) const {
    const PrimRef* src = data(node);
    PrimRef* dst = node.in_spare ? prims_ : spare_;
    const uint32_t n = node.end - node.begin;
    const uint32_t chunks = bin_chunks(n);
    struct ChunkSide {
      uint32_t left;
      Box4 lc, rc;
    };
    std::unique_ptr<ChunkSide[]> side(new ChunkSide[chunks]);
    auto goes_left = [&](const PrimRef& p, F4& c) {
      c = centroid4(p);
      return map.left_of(c, axis, split_bin);
    };
    auto chunk_range = [&](uint32_t c) {
      const uint32_t b = node.begin + c * kBinChunk;
      return std::pair{b, std::min(node.end, b + kBinChunk)};
    };
    par::for_range<uint32_t>(0, chunks, par::kGrainOne, [&](const par::Range<uint32_t>& r) {
      for (uint32_t c = r.begin(); c != r.end(); ++c) {
        const auto [b, e] = chunk_range(c);
        ChunkSide cs{0, Box4::empty(), Box4::empty()};
        F4 cc;
        for (uint32_t i = b; i < e; ++i) {
          if (goes_left(src[i], cc)) {
            ++cs.left;
            cs.lc.extend(cc, cc);
          } else {
            cs.rc.extend(cc, cc);
          }
        }
        side[c] = cs;
      }
    });
    // Exclusive prefix sums: chunk c writes its left side from lpos[c], its right from rpos[c].
    std::vector<uint32_t> lpos(chunks), rpos(chunks);
    uint32_t nl = 0;
    Box4 lc = Box4::empty(), rc = Box4::empty();
    for (uint32_t c = 0; c < chunks; ++c) {
      lpos[c] = node.begin + nl;
      nl += side[c].left;
      lc.extend(side[c].lc);
      rc.extend(side[c].rc);
    }
    for (uint32_t c = 0, nr = 0; c < chunks; ++c) {
      rpos[c] = node.begin + nl + nr;
      const auto [b, e] = chunk_range(c);
      nr += (e - b) - side[c].left;
    }
    par::for_range<uint32_t>(0, chunks, par::kGrainOne, [&](const par::Range<uint32_t>& r) {
      for (uint32_t c = r.begin(); c != r.end(); ++c) {
        const auto [b, e] = chunk_range(c);
        uint32_t l = lpos[c], rr = rpos[c];
        F4 cc;
        for (uint32_t i = b; i < e; ++i) dst[goes_left(src[i], cc) ? l++ : rr++] = src[i];
      }
    });
    lcb = lc.aabb();
    rcb = rc.aabb();
    return node.begin + nl;
  }

  // A child too small for the parallel path moves back to the main array: from there
  // on it is partitioned in place, and its leaves are read from there.
  void return_small_children(Item& left, Item& right) const {
    for (Item* it : {&left, &right}) {
      if (!it->in_spare || it->end - it->begin >= kParallelBinMin) continue;
      std::memcpy(prims_ + it->begin, spare_ + it->begin, size_t(it->end - it->begin) * sizeof(PrimRef));
      it->in_spare = false;
    }
  }

  // Nodes of at most kExactMax primitives: the exact SAH split, at every boundary of the
  // centroid order on every axis (the full sweep of sweep_sah, ties in centroid broken
  // by input index). At this size it costs less than clearing and sweeping the bins,
  // and it is never worse than any binned split.
  bool split_exact(const Item& node, Item& left, Item& right) const {
    const uint32_t n = node.end - node.begin;
    PrimRef* p = prims_ + node.begin;  // small nodes always live in the main array
    const double area = node.bounds.area();
    ExactSplit es;
    find_exact_split(p, n, area, common_, es);
    if (detail::sah_make_leaf(common_, n, true, detail::sah_leaf_cost(common_, area, n), es.cost)) return false;
    PrimRef tmp[kExactMax];
    Box4 lb, rb, lc, rc;
    apply_exact_split(p, n, es, tmp, lb, rb, lc, rc);
    left = {node.begin, node.begin + es.k, lb.aabb(), lc.aabb(), false};
    right = {node.begin + es.k, node.end, rb.aabb(), rc.aabb(), false};
    return true;
  }

  void split_middle(const Item& node, Item& left, Item& right) const {
    const uint32_t mid = node.begin + (node.end - node.begin) / 2;
    left.begin = node.begin;
    left.end = mid;
    right.begin = mid;
    right.end = node.end;
    left.in_spare = right.in_spare = node.in_spare;
    range_bounds(data(left), left.begin, left.end, left.bounds, left.cbounds);
    range_bounds(data(right), right.begin, right.end, right.bounds, right.cbounds);
    return_small_children(left, right);
  }

  PrimRef* prims_;
  PrimRef* spare_;
  const CommonConfig& common_;
  uint32_t bins_;
};

void build_into(Tree& tree, const BuildInput& in, const BinnedSahConfig& cfg) {
  const uint32_t n = in.size();

  // Unfilled and on huge pages (detail/huge_pages.hpp): the parallel passes below take
  // the first-touch faults, and far fewer of them.
  detail::HugeBuffer<PrimRef> prims = detail::huge_buffer<PrimRef>(n);
  // Only nodes of kParallelBinMin or more primitives use the spare array.
  detail::HugeBuffer<PrimRef> spare;
  if (n >= kParallelBinMin) spare = detail::huge_buffer<PrimRef>(n);
  // Root boxes over fixed chunks merged in order (the same rule as the bins).
  const uint32_t chunks = bin_chunks(n);
  std::vector<Aabb> chunk_bounds(chunks), chunk_cbounds(chunks);
  BinnedSplitter s(prims.get(), spare.get(), cfg.common, cfg.bins);
  par::for_range<uint32_t>(0, chunks, par::kGrainOne, [&](const par::Range<uint32_t>& r) {
    for (uint32_t c = r.begin(); c != r.end(); ++c) {
      const uint32_t b = c * kBinChunk, e = std::min(n, b + kBinChunk);
      for (uint32_t k = b; k < e; ++k) prims[k] = PrimRef::of(in.bounds[k], k);
      range_bounds(prims.get(), b, e, chunk_bounds[c], chunk_cbounds[c]);
    }
  });
  BinnedSplitter::Item root{0, n, {}, {}, false};
  for (uint32_t c = 0; c < chunks; ++c) {
    root.bounds.extend(chunk_bounds[c]);
    root.cbounds.extend(chunk_cbounds[c]);
  }

  detail::build_top_down(s, root, tree.nodes);
  tree.refs.resize(n);
  par::for_range<uint32_t>(0, n, kBinChunk, [&](const par::Range<uint32_t>& r) {
    for (uint32_t k = r.begin(); k != r.end(); ++k) tree.refs[k] = in.ids[prims[k].id];
  });
}

}  // namespace

Tree build_binned_sah(const BuildInput& in, const BinnedSahConfig& cfg, Executor& exec) {
  Tree tree;
  if (in.size() > 0) exec.run([&] { build_into(tree, in, cfg); });
  return tree;
}

namespace {

BVHLAB_REGISTER(builder_entry<BinnedSahConfig>(
    "binned_sah",
    "binned SAH (Wald 2007), parallel over primitives at the top and over subtrees below; the default builder",
    {integer_param(&BinnedSahConfig::bins, "bins", 4u, kMaxBins,
                   "bins per axis of big nodes (small ones use 8 + n/16); 8-32 is the useful range")},
    [](const BuildContext& ctx, const BinnedSahConfig& cfg) { return build_binned_sah(ctx.input, cfg, ctx.exec); }));

}  // namespace
}  // namespace bvhlab
