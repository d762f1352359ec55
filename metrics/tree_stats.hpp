// Shape statistics of a finished tree, in the spirit of Embree's bvh_statistics and
// the leaf-size distribution that Aila, Karras, Laine 2013 ("On quality metrics of
// bounding volume hierarchies", HPG) show to matter beside SAH. Pure counting: the
// numbers are exact and independent of how the tree was built.
#pragma once

#include <cstdint>
#include <vector>

#include "core/tree.hpp"

namespace bvhlab {

struct TreeStats {
  uint64_t nodes = 0;
  uint64_t inner = 0;
  uint64_t leaves = 0;
  uint64_t refs = 0;         // length of the reference array (> triangles with spatial splits)
  uint32_t max_depth = 0;    // edges from the root to the deepest leaf (a lone root leaf: 0)
  double mean_depth = 0.0;   // per-leaf mean of leaf depths (every leaf counts once)
  double mean_ref_depth = 0.0;  // ref-weighted: mean depth at which a reference is found
  std::vector<uint64_t> leaf_size_histogram;  // [s] = number of leaves holding s refs; [0] always 0
  double mean_leaf_size = 0.0;   // refs / leaves
  uint32_t max_leaf_size = 0;
  uint64_t memory_bytes = 0;     // nodes * 32 + refs * 4: the tree file's payload (docs/tree-format.md)
};

// An empty tree (no nodes) gives all zeros. Throws InternalError on a child index
// that does not point forward or a leaf range outside the references.
TreeStats tree_stats(const Tree& tree);

}  // namespace bvhlab
