#include "metrics/tree_stats.hpp"

#include <algorithm>

#include "core/tree_walk.hpp"

namespace bvhlab {

TreeStats tree_stats(const Tree& tree) {
  TreeStats s;
  s.nodes = tree.nodes.size();
  s.refs = tree.refs.size();
  s.memory_bytes = tree_memory_bytes(tree);
  if (tree.nodes.empty()) return s;
  const std::vector<uint32_t> depth = node_depths(tree).depth;
  double depth_sum = 0.0, ref_depth_sum = 0.0;
  for (size_t i = 0; i < tree.nodes.size(); ++i) {
    const Node& n = tree.nodes[i];
    if (n.is_leaf()) {
      ++s.leaves;
      s.max_depth = std::max(s.max_depth, depth[i]);
      depth_sum += depth[i];
      ref_depth_sum += double(depth[i]) * n.count;
      s.max_leaf_size = std::max(s.max_leaf_size, n.count);
      if (s.leaf_size_histogram.size() <= n.count) s.leaf_size_histogram.resize(n.count + 1, 0);
      ++s.leaf_size_histogram[n.count];
    } else {
      ++s.inner;
    }
  }
  uint64_t leaf_refs = 0;
  for (size_t k = 0; k < s.leaf_size_histogram.size(); ++k) leaf_refs += k * s.leaf_size_histogram[k];
  s.mean_depth = depth_sum / double(s.leaves);
  s.mean_ref_depth = leaf_refs ? ref_depth_sum / double(leaf_refs) : 0.0;
  s.mean_leaf_size = double(leaf_refs) / double(s.leaves);
  return s;
}

}  // namespace bvhlab
