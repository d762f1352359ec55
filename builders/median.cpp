// Median split: the simplest top-down BVH.
//
// Method: split every node with more than max_leaf_size triangles along the longest
// axis of its centroid box, either at the object median (`mode=object`, the default:
// std::nth_element on (centroid, index), so equal centroids are ordered by index and
// the split is the same on every run) or at the spatial middle of the centroid box
// (`mode=spatial`; when every centroid falls on one side, e.g. for coincident
// centroids, it falls back to the object median). No cost model: a node becomes a
// leaf only when it is small enough, so min_leaf_size is implied by max_leaf_size.
// Object-median trees are balanced (depth log2(n / max_leaf_size)); see the kd-tree
// and BVH literature from Kay & Kajiya 1986 on, and the survey of Meister et al. 2021.
//
// When to choose it: as a baseline that shows what the SAH buys (expect 20-60% higher
// SAH cost than sweep_sah or binned_sah), or when a balanced depth matters more than
// traversal cost. It is not faster to build than binned_sah by much, and lbvh is.
#include <algorithm>

#include "builders/median.hpp"
#include "builders/detail/top_down.hpp"
#include "core/error.hpp"

namespace bvhlab {
namespace {

class MedianSplitter {
 public:
  struct Item {
    uint32_t begin = 0, end = 0;
    Aabb bounds;
  };

  MedianSplitter(const BuildInput& in, const CommonConfig& common, MedianMode mode, uint32_t* order)
      : in_(in), common_(common), mode_(mode), order_(order) {}

  bool split(const Item& node, Item& left, Item& right) const {
    const uint32_t n = node.end - node.begin;
    if (n <= common_.max_leaf_size || n <= 1) return false;
    uint32_t* first = order_ + node.begin;
    uint32_t* last = order_ + node.end;
    Aabb cb;
    for (const uint32_t* p = first; p != last; ++p) cb.extend(in_.centroids[*p]);
    const int axis = cb.largest_axis();

    uint32_t* mid = nullptr;
    if (mode_ == MedianMode::kSpatial) {
      const float pos = cb.center()[axis];
      mid = std::partition(first, last, [&](uint32_t k) { return in_.centroids[k][axis] < pos; });
      if (mid == first || mid == last) mid = nullptr;
    }
    if (!mid) {
      mid = first + n / 2;
      std::nth_element(first, mid, last, [&](uint32_t a, uint32_t b) {
        const float ca = in_.centroids[a][axis], cb_ = in_.centroids[b][axis];
        return ca < cb_ || (ca == cb_ && a < b);
      });
    }
    const uint32_t m = static_cast<uint32_t>(mid - order_);
    left = {node.begin, m, range_bounds(node.begin, m)};
    right = {m, node.end, range_bounds(m, node.end)};
    return true;
  }

  Aabb range_bounds(uint32_t b, uint32_t e) const {
    return detail::leaf_bounds(b, e - b, [&](uint32_t k) { return in_.bounds[order_[k]]; });
  }

 private:
  const BuildInput& in_;
  const CommonConfig& common_;
  MedianMode mode_;
  uint32_t* order_;
};

}  // namespace

Tree build_median(const BuildInput& in, const MedianConfig& cfg, Executor& exec) {
  Tree tree;
  if (in.size() == 0) return tree;
  exec.run([&] {
    std::vector<uint32_t> order(in.size());
    for (uint32_t k = 0; k < in.size(); ++k) order[k] = k;
    MedianSplitter s(in, cfg.common, cfg.mode, order.data());
    MedianSplitter::Item root{0, in.size(), s.range_bounds(0, in.size())};
    detail::build_top_down(s, root, tree.nodes);
    tree.refs = std::move(order);
    map_refs_to_ids(tree, in);
  });
  return tree;
}

namespace {

BVHLAB_REGISTER(builder_entry<MedianConfig>(
    "median", "object or spatial median split on the longest centroid axis; a no-cost-model baseline",
    {choice_param(&MedianConfig::mode, "mode", {{"object", MedianMode::kObject}, {"spatial", MedianMode::kSpatial}},
                  "object: split at the median triangle; spatial: at the middle of the centroid box (object median "
                  "if one side is empty)")},
    [](const BuildContext& ctx, const MedianConfig& cfg) { return build_median(ctx.input, cfg, ctx.exec); }));

}  // namespace
}  // namespace bvhlab
