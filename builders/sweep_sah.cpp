// Full-sweep SAH: the exact greedy top-down SAH build.
//
// Method (Wald, Boulos, Shirley 2007, "Ray tracing deformable scenes using dynamic
// bounding volume hierarchies", TOG 26(1); cost model of MacDonald & Booth 1990): at
// every node, evaluate every split position on every axis, i.e. every way of cutting
// the triangles sorted by centroid into a left and a right part, with the cost
//   ct * SA(node) + ci * (SA(L) * nL + SA(R) * nR)
// and take the cheapest, or make a leaf when ci * n * SA(node) is no more than that
// (forced split above max_leaf_size; never split at or below min_leaf_size).
// O(n log n) per level as in the paper: the triangles are sorted once per axis (by
// centroid, then index: a total order, so every run sorts alike), each node owns the
// same range [begin, end) of all three lists, and after a split the two lists not
// split on are stable-partitioned by a side flag, which keeps them sorted. One sweep
// from the right stores the right-hand areas, one from the left evaluates the costs.
// Equal costs go to the most balanced cut, so identical triangles split in the middle;
// when all centroids coincide and the node is too big for a leaf it splits at the middle
// of the index order without sweeping.
//
// When to choose it: the lowest SAH of the builders here without spatial splits
// (ANCHORS.md: a full sweep beat every binned builder on every mesh), for static scenes
// traced with many rays. It costs several times a binned build (a sort, and a sweep
// over every triangle at every level); binned_sah with 32+ bins comes within ~1%.
#include <tbb/parallel_invoke.h>
#include <tbb/parallel_sort.h>

#include <cstdlib>
#include <limits>

#include "builders/sweep_sah.hpp"
#include "core/parallel.hpp"
#include "builders/detail/sah_split.hpp"
#include "builders/detail/top_down.hpp"
#include "core/error.hpp"

namespace bvhlab {
namespace {

class SweepSplitter {
 public:
  struct Item {
    uint32_t begin = 0, end = 0;
    Aabb bounds;
  };

  SweepSplitter(const BuildInput& in, const CommonConfig& common) : in_(in), common_(common) {
    const uint32_t n = in.size();
    auto sort_axis = [&](int a) {
      std::vector<uint32_t>& v = lists_[a];
      v.resize(n);
      for (uint32_t k = 0; k < n; ++k) v[k] = k;
      tbb::parallel_sort(v.begin(), v.end(), [&](uint32_t x, uint32_t y) {
        const float cx = in.centroids[x][a], cy = in.centroids[y][a];
        return cx < cy || (cx == cy && x < y);
      });
    };
    par::invoke([&] { sort_axis(0); }, [&] { sort_axis(1); }, [&] { sort_axis(2); });
    right_area_.resize(n);
    tmp_.resize(n);
    left_side_.resize(n);
  }

  // Leaves index list 0's order; all three lists hold the same set per leaf range.
  std::vector<uint32_t>& order() { return lists_[0]; }

  Aabb range_bounds(uint32_t b, uint32_t e) const {
    return detail::leaf_bounds(b, e - b, [&](uint32_t k) { return in_.bounds[lists_[0][k]]; });
  }

  bool split(const Item& node, Item& left, Item& right) const {
    const uint32_t n = node.end - node.begin;
    if (n <= 1 || n <= common_.min_leaf_size) return false;
    const double area = node.bounds.area();

    bool coincident = true;
    for (int a = 0; a < 3 && coincident; ++a)
      coincident = in_.centroids[lists_[a][node.begin]][a] == in_.centroids[lists_[a][node.end - 1]][a];

    int best_axis = 0;
    uint32_t best_k = n / 2;  // number of triangles on the left
    double best_cost = std::numeric_limits<double>::infinity();
    if (coincident) {
      if (n <= common_.max_leaf_size) return false;
    } else {
      uint32_t best_balance = UINT32_MAX;
      for (int a = 0; a < 3; ++a) {
        const uint32_t* list = lists_[a].data() + node.begin;
        double* ra = right_area_.data() + node.begin;
        Aabb box;
        for (uint32_t i = n - 1; i >= 1; --i) {
          box.extend(in_.bounds[list[i]]);
          ra[i] = box.area();
        }
        box = Aabb{};
        for (uint32_t i = 1; i < n; ++i) {
          box.extend(in_.bounds[list[i - 1]]);
          const double cost = detail::sah_split_cost(common_, area, box.area(), i, ra[i], n - i);
          const uint32_t balance = static_cast<uint32_t>(std::abs(int64_t(2) * i - int64_t(n)));
          if (cost < best_cost || (cost == best_cost && balance < best_balance)) {
            best_cost = cost;
            best_axis = a;
            best_k = i;
            best_balance = balance;
          }
        }
      }
      if (detail::sah_make_leaf(common_, n, true, detail::sah_leaf_cost(common_, area, n), best_cost)) return false;
    }

    // Mark the sides from the list that was split on, then stable-partition the other two.
    const uint32_t mid = node.begin + best_k;
    const std::vector<uint32_t>& split_list = lists_[best_axis];
    for (uint32_t i = node.begin; i < node.end; ++i) left_side_[split_list[i]] = i < mid ? 1 : 0;
    for (int a = 0; a < 3; ++a) {
      if (a == best_axis) continue;
      uint32_t* list = lists_[a].data();
      uint32_t* tmp = tmp_.data();
      uint32_t l = node.begin, r = mid;
      for (uint32_t i = node.begin; i < node.end; ++i) {
        const uint32_t p = list[i];
        if (left_side_[p]) tmp[l++] = p;
        else tmp[r++] = p;
      }
      BVHLAB_CHECK_EQ(l, mid);
      std::copy(tmp + node.begin, tmp + node.end, list + node.begin);
    }
    left = {node.begin, mid, range_bounds(node.begin, mid)};
    right = {mid, node.end, range_bounds(mid, node.end)};
    return true;
  }

 private:
  const BuildInput& in_;
  const CommonConfig& common_;
  // Shared scratch, written by concurrent splits only inside their own ranges
  // (positions) or for their own triangles (left_side_), so tasks never collide.
  mutable std::vector<uint32_t> lists_[3];
  mutable std::vector<double> right_area_;
  mutable std::vector<uint32_t> tmp_;
  mutable std::vector<uint8_t> left_side_;
};

}  // namespace

Tree build_sweep_sah(const BuildInput& in, const SweepSahConfig& cfg, Executor& exec) {
  Tree tree;
  if (in.size() == 0) return tree;
  exec.run([&] {
    SweepSplitter s(in, cfg.common);
    SweepSplitter::Item root{0, in.size(), s.range_bounds(0, in.size())};
    detail::build_top_down(s, root, tree.nodes);
    tree.refs = std::move(s.order());
    map_refs_to_ids(tree, in);
  });
  return tree;
}

namespace {

BVHLAB_REGISTER(builder_entry<SweepSahConfig>(
    "sweep_sah",
    "full-sweep SAH over all split positions on 3 presorted axes (Wald, Boulos, Shirley 2007); lowest SAH without "
    "spatial splits",
    {}, [](const BuildContext& ctx, const SweepSahConfig& cfg) { return build_sweep_sah(ctx.input, cfg, ctx.exec); },
    {.slow = true}));

}  // namespace
}  // namespace bvhlab
