// PLOC: parallel locally-ordered clustering.
//
// Method (Meister & Bittner 2018, "Parallel Locally-Ordered Clustering for Bounding
// Volume Hierarchy Construction", IEEE TVCG 24(3)): sort the primitives along a Morton
// curve, start with one cluster per primitive, and repeat until one cluster is left:
//   1. every cluster i finds its nearest neighbour N(i) among the clusters at most
//      `radius` positions away in the current (Morton-ordered) cluster array, by the
//      distance d(i, j) = SA(box(i) u box(j)), the surface area of the merged box;
//   2. every mutual pair, N(N(i)) = i, merges into a new inner node, which takes the
//      place of the pair's left member;
//   3. the array is compacted, keeping its order (section 4 of the paper).
// It is agglomerative clustering (Walter et al. 2008) restricted to a window of the
// Morton order, which makes each step a data-parallel pass; the paper finds the trees
// close to a full-sweep SAH build, at LBVH-like cost.
//
// Determinism. The neighbour of i is the minimum over the window of a strict total
// order on unordered pairs, (d, |i - j|, (min(i, j) odd), min(i, j)): a function of
// the pair and not of the order the candidates are seen in, so the result is the same
// for any split of the work. Being a total order it also guarantees progress: following
// i -> N(i) -> N(N(i)) the pair keys strictly decrease, so the chain ends in a mutual
// pair. The key orders equal distances by index distance and then prefers pairs that
// start at an even position, because equal distances are common (instanced or
// identical triangles, regular grids) and the plain "smaller index" rule makes only one
// mutual pair per window there (every cluster points at the leftmost one): 100,000
// identical triangles needed 100,000 iterations, where this rule halves the array per
// iteration. New nodes are numbered by a prefix sum over fixed chunks of the array, so
// node ids, like the compaction, depend on counts only.
//
// Leaf collapse and layout. A merged node's subtree SAH is known when it is created
// (its children are finished clusters), so the SAH leaf decision of lbvh,
// ci*A*N <= ct*A + C(left) + C(right) for N <= max_leaf_size, is taken right there.
// The final tree is written top-down into positions fixed by the collapsed subtree
// sizes (children at first, first + 1; references of a leaf contiguous, in the
// subtree's left-first order): the nodes above kSubtreeGrain primitives serially, the
// subtrees below them as parallel tasks.
//
// When to choose it: a bottom-up build of SAH-builder quality at a fraction of its
// time; measured against the others in docs/builders.md.
#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <bit>
#include <limits>
#include <vector>

#include "builders/detail/huge_pages.hpp"
#include "builders/detail/morton.hpp"
#include "builders/detail/pod_box.hpp"
#include "builders/detail/radix_sort.hpp"
#include "builders/detail/sah_split.hpp"
#include "builders/ploc.hpp"
#include "core/error.hpp"
#include "core/parallel.hpp"
#include "core/simd.hpp"

namespace bvhlab {
namespace {

// Clusters per task of the per-iteration passes (any chunking gives the same result:
// the search is per cluster, the compaction a prefix sum of counts).
constexpr uint32_t kChunk = uint32_t(par::kGrainElements);
// Primitives below which a subtree is written by one task.
constexpr uint32_t kEmitGrain = par::kSubtreeGrain;

// Scratch arrays and their boxes: detail/pod_box.hpp.
using detail::Buffer;
using detail::PodBox;

inline PodBox merge(const PodBox& a, const PodBox& b) {
  PodBox m;
  for (int k = 0; k < 3; ++k) {
    m.lo[k] = std::min(a.lo[k], b.lo[k]);
    m.hi[k] = std::max(a.hi[k], b.hi[k]);
  }
  return m;
}

// Extents in double: a float difference of two finite coordinates can overflow to inf,
// and inf * 0 would put a NaN into the order the neighbour search relies on.
inline double area(const PodBox& b) {
  return surface_area(double(b.hi[0]) - b.lo[0], double(b.hi[1]) - b.lo[1], double(b.hi[2]) - b.lo[2]);
}

// The neighbour search runs on 4 lanes at a time (core/simd.hpp's Lanes4: SSE2, the
// x86-64 baseline, so no dispatch). It was 90% of the build with a scalar search in
// double, one branchy min per candidate.
using L4 = simd::Lanes4;
using simd::F4;
using simd::I4;
constexpr uint32_t kLanes = L4::N;

// The cluster array's boxes as six planes of floats (lo x y z, hi x y z), padded on
// both sides so that a window's loads stay inside the allocation; lanes beyond the
// array are masked by index, whatever the padding holds.
class SoaBoxes {
 public:
  SoaBoxes(uint32_t n, uint32_t radius)
      : pad_((radius + kLanes - 1) / kLanes * kLanes + kLanes),
        stride_(size_t(n) + 2 * pad_),
        data_(detail::huge_buffer<float>(6 * stride_)) {
    for (int k = 0; k < 6; ++k) {
      std::fill_n(data_.get() + k * stride_, pad_, 0.f);
      std::fill_n(data_.get() + k * stride_ + pad_ + n, pad_, 0.f);
    }
  }
  const float* plane(int k) const { return data_.get() + k * stride_ + pad_; }
  void set(uint32_t i, const PodBox& b) {
    for (int k = 0; k < 3; ++k) {
      at(k, i) = b.lo[k];
      at(k + 3, i) = b.hi[k];
    }
  }
  PodBox get(uint32_t i) const {
    PodBox b;
    for (int k = 0; k < 3; ++k) {
      b.lo[k] = plane(k)[i];
      b.hi[k] = plane(k + 3)[i];
    }
    return b;
  }
  void copy(uint32_t i, const SoaBoxes& from, uint32_t j) {
    for (int k = 0; k < 6; ++k) at(k, i) = from.plane(k)[j];
  }
  // Zeros behind the first c entries, so that stale boxes are not read as garbage.
  void clear_after(uint32_t c) {
    for (int k = 0; k < 6; ++k) std::fill_n(&at(k, c), pad_, 0.f);
  }

 private:
  float& at(int k, uint32_t i) { return data_[k * stride_ + pad_ + i]; }
  size_t pad_, stride_;
  Buffer<float> data_;
};

// The nearest neighbour of cluster i within +-radius, by the pair order of the file
// comment, as one minimum over 32-bit keys: the distance's float bits (non-negative, so
// they order as integers) with the low bits replaced by the pair's tie rank
// ((gap - 1) << 2 | (pair start odd) << 1 | (neighbour on the right)). The rank needs
// log2(4 radius) bits, which quantizes the distance to 2^-17 (radius 16) .. 2^-13
// (radius 256) relative: nearer than that counts as a tie, resolved by the rank. Keys
// are a function of the pair, so both ends of it agree.
class Window {
 public:
  explicit Window(uint32_t radius)
      : r_(radius), blocks_((radius + kLanes - 1) / kLanes), rank_mask_((1u << std::bit_width(4 * radius - 1)) - 1) {
    for (uint32_t parity = 0; parity < 2; ++parity) {
      left_[parity].assign(blocks_ * kLanes, kExcluded);
      right_[parity].assign(blocks_ * kLanes, kExcluded);
      for (uint32_t t = 0; t < r_; ++t) {
        const uint32_t gap_left = r_ - t, gap_right = t + 1;  // left lane t is j = i - r + t
        left_[parity][t] = int32_t((gap_left - 1) << 2 | ((parity ^ gap_left) & 1) << 1);
        right_[parity][t] = int32_t((gap_right - 1) << 2 | parity << 1 | 1);
      }
    }
  }

  uint32_t nearest(const SoaBoxes& b, uint32_t c, uint32_t i) const {
    const float* p[6];
    F4 own[6];
    for (int k = 0; k < 6; ++k) {
      p[k] = b.plane(k);
      own[k] = L4::splat(p[k][i]);
    }
    const int32_t keep = int32_t(0x7fffffffu & ~rank_mask_);
    const I4 iota = {0, 1, 2, 3};
    const I4 count = L4::splat(int32_t(c));
    I4 best = L4::splat(kExcluded);
    auto scan = [&](int64_t j0, const int32_t* ranks) {
      for (uint32_t blk = 0; blk < blocks_; ++blk, j0 += kLanes) {
        F4 e[3];
        for (int k = 0; k < 3; ++k) {
          e[k] = L4::max(own[k + 3], L4::loadu(p[k + 3] + j0)) - L4::min(own[k], L4::loadu(p[k] + j0));
          // A difference of finite floats may overflow; inf * 0 would be a NaN.
          e[k] = L4::min(e[k], L4::splat(std::numeric_limits<float>::max()));
        }
        const F4 half_area = e[0] * e[1] + e[1] * e[2] + e[2] * e[0];
        I4 key = (L4::bits(half_area) & keep) | L4::loadu(ranks + blk * kLanes);
        const I4 j = L4::splat(int32_t(j0)) + iota;
        key |= ((j < 0) | (j >= count)) & kExcluded;
        best = L4::min(key, best);
      }
    };
    scan(int64_t(i) - r_, left_[i & 1].data());
    scan(int64_t(i) + 1, right_[i & 1].data());
    int32_t m = best[0];
    for (uint32_t k = 1; k < kLanes; ++k) m = std::min(m, best[k]);
    const uint32_t rank = uint32_t(m) & rank_mask_, gap = (rank >> 2) + 1;
    return rank & 1 ? i + gap : i - gap;
  }

 private:
  static constexpr int32_t kExcluded = std::numeric_limits<int32_t>::max();
  uint32_t r_, blocks_, rank_mask_;
  std::vector<int32_t> left_[2], right_[2];  // ranks per lane, by the parity of i
};

// The reference for Window::nearest: the pair order of the file comment taken literally,
// distances in double, no quantization.
uint32_t nearest_exact(const SoaBoxes& b, uint32_t c, uint32_t i, uint32_t radius) {
  const PodBox own = b.get(i);
  const uint32_t lo = i > radius ? i - radius : 0, hi = uint32_t(std::min<uint64_t>(c - 1, uint64_t(i) + radius));
  double best_d = std::numeric_limits<double>::infinity();
  uint32_t best_gap = 0, best_odd = 0, best_min = 0, best = i;
  for (uint32_t j = lo; j <= hi; ++j) {
    if (j == i) continue;
    const double d = area(merge(own, b.get(j)));
    const uint32_t gap = j > i ? j - i : i - j, mn = std::min(i, j), odd = mn & 1;
    if (best == i || d < best_d ||
        (d == best_d && (gap < best_gap || (gap == best_gap && (odd < best_odd || (odd == best_odd && mn < best_min)))))) {
      best_d = d;
      best_gap = gap;
      best_odd = odd;
      best_min = mn;
      best = j;
    }
  }
  return best;
}

struct Kids {
  uint32_t left, right;
};

class PlocBuilder {
 public:
  PlocBuilder(const BuildInput& in, const PlocConfig& cfg) : in_(in), cfg_(cfg), common_(cfg.common) {}

  void build(Tree& tree) {
    tree.nodes.clear();
    tree.refs.clear();
    tree.spatial_splits = false;
    n_ = in_.size();
    if (n_ == 0) return;
    // Node ids run to 2n - 2; cluster positions are int32 lanes in the search.
    BVHLAB_CHECK_LT(uint64_t(n_), uint64_t(std::numeric_limits<uint32_t>::max() / 2));

    sort_by_morton();
    const uint32_t root = cluster();

    const uint32_t node_count = nodes_of(root);
    detail::reserve_huge(tree.nodes, node_count);
    detail::reserve_huge(tree.refs, n_);
    tree.nodes.resize(node_count);
    tree.refs.resize(n_);
    emit(tree, root);
  }

 private:
  // Morton order into order_, the leaf boxes gathered into that order (leaf_box_), and
  // the first cluster array (cluster k = sorted primitive k).
  void sort_by_morton() {
    const detail::MortonGrid grid(detail::centroid_bounds(in_.centroids), cfg_.bits);
    Buffer<uint64_t> codes = detail::huge_buffer<uint64_t>(n_);
    order_ = detail::huge_buffer<uint32_t>(n_);
    leaf_box_ = detail::huge_buffer<PodBox>(n_);
    ids_[0] = detail::huge_buffer<uint32_t>(n_);
    detail::sort_by_morton(in_.centroids, grid, cfg_.bits, order_.get(), codes.get(), [&](uint32_t k) {
      leaf_box_[k] = PodBox::of(in_.bounds[order_[k]]);
      ids_[0][k] = k;
    });
  }

  // Node ids: 0..n-1 the sorted primitives (leaves), n..2n-2 the merged clusters in
  // the order they were made.
  const PodBox& box_of(uint32_t id) const { return id < n_ ? leaf_box_[id] : inner_box_[id - n_]; }
  double cost_of(uint32_t id) const { return id < n_ ? double(common_.ci) * area(leaf_box_[id]) : inner_cost_[id - n_]; }
  uint32_t prims_of(uint32_t id) const { return id < n_ ? 1u : inner_prims_[id - n_]; }
  // Nodes of the collapsed subtree; 1 = it is one leaf.
  uint32_t nodes_of(uint32_t id) const { return id < n_ ? 1u : inner_nodes_[id - n_]; }

  // The clustering loop; returns the root's id.
  uint32_t cluster() {
    const uint32_t inner = n_ - 1;
    inner_box_ = detail::huge_buffer<PodBox>(std::max(inner, 1u));
    inner_cost_ = detail::huge_buffer<double>(std::max(inner, 1u));
    inner_prims_ = detail::huge_buffer<uint32_t>(std::max(inner, 1u));
    inner_nodes_ = detail::huge_buffer<uint32_t>(std::max(inner, 1u));
    inner_kids_ = detail::huge_buffer<Kids>(std::max(inner, 1u));
    if (n_ == 1) return 0;
    ids_[1] = detail::huge_buffer<uint32_t>(n_);
    neighbour_ = detail::huge_buffer<uint32_t>(n_);
    SoaBoxes boxes[2] = {SoaBoxes(n_, cfg_.radius), SoaBoxes(n_, cfg_.radius)};
    par::for_range<uint32_t>(0, n_, par::kGrainElements, [&](const par::Range<uint32_t>& r) {
      for (uint32_t k = r.begin(); k != r.end(); ++k) boxes[0].set(k, leaf_box_[k]);
    });
    const Window window(cfg_.radius);

    int cur = 0;
    uint32_t c = n_, next_id = n_;
    while (c > 1) {
      const uint32_t chunks = (c + kChunk - 1) / kChunk;
      const SoaBoxes& in_boxes = boxes[cur];
      par::for_chunks<uint32_t>(c, kChunk, [&](uint32_t, uint32_t b, uint32_t e) {
        if (cfg_.exact_search) {
          for (uint32_t i = b; i != e; ++i) neighbour_[i] = nearest_exact(in_boxes, c, i, cfg_.radius);
        } else {
          for (uint32_t i = b; i != e; ++i) neighbour_[i] = window.nearest(in_boxes, c, i);
        }
      });

      // Survivors and merges per chunk, then their offsets.
      std::vector<uint32_t> kept(chunks), made(chunks);
      par::for_chunks<uint32_t>(c, kChunk, [&](uint32_t ch, uint32_t b, uint32_t e) {
        uint32_t k = 0, m = 0;
        for (uint32_t i = b; i != e; ++i) {
          const uint32_t j = neighbour_[i];
          const bool mutual = neighbour_[j] == i;
          k += !mutual || i < j;
          m += mutual && i < j;
        }
        kept[ch] = k;
        made[ch] = m;
      });
      uint32_t kept_total = 0, made_total = 0;
      for (uint32_t ch = 0; ch < chunks; ++ch) {
        const uint32_t k = kept[ch], m = made[ch];
        kept[ch] = kept_total;
        made[ch] = made_total;
        kept_total += k;
        made_total += m;
      }
      BVHLAB_CHECK_LT(0u, made_total);  // the pair order guarantees a mutual pair

      const uint32_t* ids = ids_[cur].get();
      uint32_t* out_ids = ids_[cur ^ 1].get();
      SoaBoxes& out_boxes = boxes[cur ^ 1];
      par::for_chunks<uint32_t>(c, kChunk, [&](uint32_t ch, uint32_t b, uint32_t e) {
        uint32_t k = kept[ch], id = next_id + made[ch];
        for (uint32_t i = b; i != e; ++i) {
          const uint32_t j = neighbour_[i];
          const bool mutual = neighbour_[j] == i;
          if (!mutual) {
            out_ids[k] = ids[i];
            out_boxes.copy(k, in_boxes, i);
            ++k;
          } else if (i < j) {
            make_node(id, ids[i], ids[j], in_boxes.get(i), in_boxes.get(j));
            out_ids[k] = id;
            out_boxes.set(k, inner_box_[id - n_]);
            ++k;
            ++id;
          }
        }
      });
      out_boxes.clear_after(kept_total);
      next_id += made_total;
      c = kept_total;
      cur ^= 1;
    }
    BVHLAB_CHECK_EQ(next_id, 2 * n_ - 1);
    neighbour_.reset();
    return ids_[cur][0];
  }

  void make_node(uint32_t id, uint32_t left, uint32_t right, const PodBox& lb, const PodBox& rb) {
    const uint32_t slot = id - n_;
    const PodBox box = merge(lb, rb);
    const uint32_t prims = prims_of(left) + prims_of(right);
    const double a = area(box);
    const double split = double(common_.ct) * a + cost_of(left) + cost_of(right);
    const double leaf = detail::sah_leaf_cost(common_, a, prims);
    // The leaf-or-split rule of the top-down builders; collapse=none keeps only the
    // leaves min_leaf_size forces.
    const bool make_leaf =
        cfg_.collapse_sah ? detail::sah_make_leaf(common_, prims, true, leaf, split) : prims <= common_.min_leaf_size;
    inner_box_[slot] = box;
    inner_prims_[slot] = prims;
    inner_cost_[slot] = make_leaf ? leaf : split;
    inner_nodes_[slot] = make_leaf ? 1u : 1u + nodes_of(left) + nodes_of(right);
    inner_kids_[slot] = {left, right};
  }

  // What a node of the output needs: the temporary node, its slot and, for an inner
  // node, where its descendants go; for a leaf, where its references go.
  struct Place {
    uint32_t id, pos, region, ref_first;
  };

  void emit(Tree& tree, uint32_t root) const {
    // Subtrees at or below kEmitGrain primitives become tasks; the nodes above them are
    // few (about 2n / kEmitGrain) and are written here, without recursion, since a
    // clustering of pathological input may be a deep chain.
    std::vector<Place> tasks, stack{{root, 0, 1, 0}};
    while (!stack.empty()) {
      const Place p = stack.back();
      stack.pop_back();
      if (prims_of(p.id) <= kEmitGrain || nodes_of(p.id) == 1) {
        tasks.push_back(p);
        continue;
      }
      write_inner(tree, p, stack);
    }
    par::for_each_index<size_t>(tasks.size(), [&](size_t t) {
      std::vector<Place> local{tasks[t]};
      while (!local.empty()) {
        const Place p = local.back();
        local.pop_back();
        if (nodes_of(p.id) == 1) write_leaf(tree, p);
        else write_inner(tree, p, local);
      }
    });
  }

  // Children at region and region + 1, then the left child's descendants, then the
  // right child's; the left child's references before the right child's.
  void write_inner(Tree& tree, const Place& p, std::vector<Place>& todo) const {
    Node& node = tree.nodes[p.pos];
    node.bounds = box_of(p.id).aabb();
    node.first = p.region;
    node.count = 0;
    const Kids k = inner_kids_[p.id - n_];
    todo.push_back({k.right, p.region + 1, p.region + 1 + nodes_of(k.left), p.ref_first + prims_of(k.left)});
    todo.push_back({k.left, p.region, p.region + 2, p.ref_first});
  }

  void write_leaf(Tree& tree, const Place& p) const {
    Node& node = tree.nodes[p.pos];
    node.bounds = box_of(p.id).aabb();
    node.first = p.ref_first;
    node.count = prims_of(p.id);
    // A leaf holds at most kMaxLeafSize primitives, so its subtree has fewer levels.
    std::array<uint32_t, kMaxLeafSize + 1> stack;
    uint32_t top = 0, out = p.ref_first;
    stack[top++] = p.id;
    while (top) {
      const uint32_t id = stack[--top];
      if (id < n_) {
        tree.refs[out++] = in_.ids[order_[id]];
        continue;
      }
      const Kids k = inner_kids_[id - n_];
      stack[top++] = k.right;
      stack[top++] = k.left;
    }
  }

  const BuildInput& in_;
  PlocConfig cfg_;
  const CommonConfig& common_;
  uint32_t n_ = 0;
  Buffer<uint32_t> order_;   // order_[k]: input index of the k-th primitive in Morton order
  Buffer<PodBox> leaf_box_;  // leaf_box_[k]: its box
  // Merged clusters, by id - n.
  Buffer<PodBox> inner_box_;
  Buffer<double> inner_cost_;    // SAH of the collapsed subtree (not root-normalized)
  Buffer<uint32_t> inner_prims_;
  Buffer<uint32_t> inner_nodes_;
  Buffer<Kids> inner_kids_;
  // The cluster array's node ids, two for the compaction (its boxes: SoaBoxes).
  Buffer<uint32_t> ids_[2];
  Buffer<uint32_t> neighbour_;
};

}  // namespace

Tree build_ploc(const BuildInput& in, const PlocConfig& cfg, Executor& exec) {
  Tree tree;
  // Writes scene ids directly (in parallel), so no map_refs_to_ids afterwards.
  exec.run([&] { PlocBuilder(in, cfg).build(tree); });
  return tree;
}

namespace {

BVHLAB_REGISTER(builder_entry<PlocConfig>(
    "ploc",
    "PLOC, parallel locally-ordered clustering (Meister & Bittner 2018): Morton order, then mutual nearest "
    "neighbours by merged-box area within +-radius merge, repeated; SAH leaf collapse. Near SAH-builder quality "
    "bottom-up at a fraction of binned_sah's time",
    {
        integer_param(&PlocConfig::radius, "radius", 1u, kMaxPlocRadius,
                      "neighbours searched on each side in the Morton-ordered cluster array; time grows linearly"),
        choice_param(&PlocConfig::bits, "bits", {{"30", detail::MortonBits::k30}, {"63", detail::MortonBits::k63}},
                     "Morton code length: 10 or 21 bits per axis"),
        choice_param(&PlocConfig::collapse_sah, "collapse", {{"sah", true}, {"none", false}},
                     "sah: merge subtrees into leaves where SAH prefers (<= max_leaf_size); none: leaves of "
                     "min_leaf_size triangles"),
        choice_param(&PlocConfig::exact_search, "search", {{"simd", false}, {"exact", true}},
                     "simd: 4-lane float search (distance quantized to 2^-17..2^-13); exact: scalar double "
                     "reference, slow"),
    },
    [](const BuildContext& ctx, const PlocConfig& cfg) { return build_ploc(ctx.input, cfg, ctx.exec); }));

}  // namespace
}  // namespace bvhlab
