// check_tree: the invariants of docs/tree-format.md, each violation reported as one line.
// Every builder and pass is run through this in the tests, and `bvhlab check` exposes
// it to users. It must never trust the tree: indices are range-checked before use.
#include <algorithm>
#include <cmath>
#include <sstream>

#include "core/scene.hpp"
#include "core/tree.hpp"

namespace bvhlab {
namespace {

std::string box_str(const Aabb& b) {
  std::ostringstream os;
  os.precision(9);
  os << "[" << b.min.x << "," << b.min.y << "," << b.min.z << " .. " << b.max.x << "," << b.max.y << "," << b.max.z << "]";
  return os.str();
}

class Reporter {
 public:
  explicit Reporter(size_t max_per_kind) : max_(max_per_kind) {}
  void add(int kind, const std::string& line) {
    if (kind >= int(counts_.size())) counts_.resize(kind + 1, 0);
    if (++counts_[kind] <= max_) out_.push_back(line);
    else if (counts_[kind] == max_ + 1) out_.push_back("... (more of the same kind not listed)");
  }
  std::vector<std::string> take() { return std::move(out_); }

 private:
  size_t max_;
  std::vector<size_t> counts_;
  std::vector<std::string> out_;
};

enum Kind { kStructure, kContain, kLeafSize, kRefRange, kExcluded, kMissing, kDuplicate, kLeafBox, kCoverage, kOrphanRef };

// Sample points of the triangle (vertices, edge points, interior) that must each lie
// in one of the boxes of the leaves that reference it. Exact coverage would need
// polygon clipping; a dense barycentric grid catches every real builder bug we know
// of (a lost piece of a split triangle) and stays cheap.
bool covered(const Triangle& t, const std::vector<Aabb>& boxes) {
  constexpr int kSteps = 8;
  for (int a = 0; a <= kSteps; ++a)
    for (int b = 0; a + b <= kSteps; ++b) {
      const int c = kSteps - a - b;
      // In double: a float sum of the weighted vertices overflows beyond ~4e37.
      const bool vertex = a == kSteps || b == kSteps || c == kSteps;
      double p[3];
      for (int k = 0; k < 3; ++k)
        p[k] = (double(t.v0[k]) * a + double(t.v1[k]) * b + double(t.v2[k]) * c) / kSteps;
      bool in = false;
      for (const Aabb& box : boxes) {
        // Interior sample points are rounded, so allow one float ulp-ish slack there;
        // vertices (exact in double) must be contained exactly.
        bool inside = true;
        for (int k = 0; k < 3 && inside; ++k) {
          const double lo = box.min[k], hi = box.max[k];
          const double e = vertex ? 0.0 : std::max(std::fabs(lo), std::fabs(hi)) * 1e-6;
          inside = p[k] >= lo - e && p[k] <= hi + e;
        }
        if (inside) { in = true; break; }
      }
      if (!in) return false;
    }
  return true;
}

}  // namespace

std::vector<std::string> check_tree(const Tree& tree, const Scene& scene, uint32_t max_leaf_size, size_t max_reports) {
  Reporter r(max_reports);
  const uint32_t n = static_cast<uint32_t>(tree.nodes.size());
  const uint32_t tri_count = scene.triangle_count();
  const uint32_t included = scene.included_count();

  if (n == 0) {
    if (included != 0) r.add(kStructure, "tree has no nodes but the scene has " + std::to_string(included) + " triangles");
    if (!tree.refs.empty()) r.add(kStructure, "tree has no nodes but " + std::to_string(tree.refs.size()) + " references");
    return r.take();
  }

  std::vector<uint8_t> parents(n, 0);
  std::vector<uint32_t> ref_owner(tree.refs.size(), UINT32_MAX);
  std::vector<uint32_t> seen(tri_count, 0);
  std::vector<std::vector<Aabb>> leaf_boxes;
  if (tree.spatial_splits) leaf_boxes.resize(tri_count);

  for (uint32_t i = 0; i < n; ++i) {
    const Node& node = tree.nodes[i];
    const std::string id = "node " + std::to_string(i);
    if (node.bounds.is_empty()) r.add(kStructure, id + " is empty (box " + box_str(node.bounds) + ")");
    if (!node.is_leaf()) {
      if (node.first <= i || uint64_t(node.first) + 1 >= n) {
        r.add(kStructure, id + " has children " + std::to_string(node.first) + "," + std::to_string(uint64_t(node.first) + 1) +
                              ": each child index must be greater than its parent's and below " + std::to_string(n));
        continue;
      }
      for (uint32_t c = node.first; c <= node.first + 1; ++c) {
        if (parents[c] < 255) ++parents[c];
        if (!node.bounds.contains(tree.nodes[c].bounds))
          r.add(kContain, id + " box " + box_str(node.bounds) + " does not contain child " + std::to_string(c) + " box " +
                              box_str(tree.nodes[c].bounds));
      }
      continue;
    }
    if (max_leaf_size != 0 && node.count > max_leaf_size)
      r.add(kLeafSize, id + " holds " + std::to_string(node.count) + " triangles, above max_leaf_size " + std::to_string(max_leaf_size));
    if (uint64_t(node.first) + node.count > tree.refs.size()) {
      r.add(kRefRange, id + " references " + std::to_string(node.first) + "+" + std::to_string(node.count) +
                           " beyond the " + std::to_string(tree.refs.size()) + " references");
      continue;
    }
    for (uint32_t k = node.first; k < node.first + node.count; ++k) {
      if (ref_owner[k] != UINT32_MAX)
        r.add(kStructure, "reference " + std::to_string(k) + " is in both node " + std::to_string(ref_owner[k]) + " and " + id);
      ref_owner[k] = i;
      const uint32_t t = tree.refs[k];
      if (t >= tri_count) {
        r.add(kRefRange, id + " references triangle " + std::to_string(t) + " but the scene has " + std::to_string(tri_count));
        continue;
      }
      if (scene.is_excluded(t)) {
        r.add(kExcluded, id + " references triangle " + std::to_string(t) + ", which is excluded (non-finite)");
        continue;
      }
      ++seen[t];
      if (tree.spatial_splits) {
        leaf_boxes[t].push_back(node.bounds);
      } else if (!node.bounds.contains(scene.triangles[t].bounds())) {
        r.add(kLeafBox, id + " box " + box_str(node.bounds) + " does not contain its triangle " + std::to_string(t) + " " +
                            box_str(scene.triangles[t].bounds()));
      }
    }
  }

  if (parents[0] != 0) r.add(kStructure, "root (node 0) is the child of another node");
  for (uint32_t i = 1; i < n; ++i)
    if (parents[i] != 1)
      r.add(kStructure, "node " + std::to_string(i) + " is the child of " + std::to_string(parents[i]) +
                            " nodes (every node but the root must have exactly one parent)");
  for (size_t k = 0; k < ref_owner.size(); ++k)
    if (ref_owner[k] == UINT32_MAX) r.add(kOrphanRef, "reference " + std::to_string(k) + " belongs to no leaf");

  for (uint32_t t = 0; t < tri_count; ++t) {
    if (scene.is_excluded(t)) continue;
    if (seen[t] == 0) r.add(kMissing, "triangle " + std::to_string(t) + " is in no leaf");
    else if (seen[t] > 1 && !tree.spatial_splits)
      r.add(kDuplicate, "triangle " + std::to_string(t) + " is referenced " + std::to_string(seen[t]) +
                            " times but the tree does not set flag bit 0 (spatial splits)");
    else if (tree.spatial_splits && !covered(scene.triangles[t], leaf_boxes[t]))
      r.add(kCoverage, "triangle " + std::to_string(t) + " is not covered by the " + std::to_string(leaf_boxes[t].size()) +
                           " leaf boxes that reference it");
  }
  return r.take();
}

}  // namespace bvhlab
