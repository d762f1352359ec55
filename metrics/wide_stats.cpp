#include "metrics/wide_stats.hpp"
#include <vector>

namespace bvhlab {

namespace {

// The wide SAH with each used slot's box from box_of(node, slot): the exact boxes, or
// a quantized tree's decoded ones.
template <int W, class BoxOf>
void wide_sah(const WideTree<W>& t, float ct, float ci, BoxOf&& box_of, LayoutStats& s, SahResult& sah) {
  sah.ct = ct;
  sah.ci = ci;
  const double root = t.bounds.area();
  const double norm = root > 0.0 ? 1.0 / root : 0.0;
  auto area = [&](const Aabb& b) { return root > 0.0 ? b.area() * norm : 1.0; };
  double inner = area(t.bounds);
  double leaf = 0.0;
  size_t used = 0, leaves = 0;
  std::vector<double> node_area(t.nodes.size(), 0.0);  // each node's own box, from its parent's slot
  std::vector<uint32_t> node_used(t.nodes.size(), 0);
  node_area[0] = area(t.bounds);
  for (size_t i = 0; i < t.nodes.size(); ++i) {
    const WideNode<W>& n = t.nodes[i];
    for (int k = 0; k < W; ++k) {
      if (n.empty(k)) continue;
      ++used;
      ++node_used[i];
      const double a = area(box_of(i, k));
      if (n.is_leaf(k)) {
        ++leaves;
        leaf += a * n.count[k];
      } else {
        inner += a;
        node_area[n.child[k]] = a;
      }
    }
  }
  for (size_t i = 0; i < t.nodes.size(); ++i) sah.expected_box_tests += node_area[i] * node_used[i];
  sah.expected_tri_tests = leaf;
  s.leaves = leaves;
  s.fill_rate = double(used) / double(t.nodes.size() * W);
  sah.inner = inner * ct;
  sah.leaf = leaf * ci;
  sah.cost = sah.inner + sah.leaf;
}

}  // namespace

template <int W>
LayoutStats wide_stats(const WideTree<W>& t, float ct, float ci) {
  LayoutStats s;
  s.width = W;
  s.sah.ct = ct;
  s.sah.ci = ci;
  s.nodes = t.nodes.size();
  s.memory_bytes = wide_memory_bytes(t);
  s.inner_bytes = wide_inner_bytes(t);
  s.leaf_bytes = wide_leaf_bytes(t);
  s.quantized = t.quantized();
  if (t.nodes.empty()) return s;
  auto exact = [&](size_t i, int k) { return t.nodes[i].box(k); };
  if (!t.quantized()) {
    wide_sah(t, ct, ci, exact, s, s.sah);
    return s;
  }
  wide_sah(t, ct, ci, [&](size_t i, int k) { return t.qnodes[i].box(k); }, s, s.sah);
  wide_sah(t, ct, ci, exact, s, s.sah_exact);
  double sum_q = 0.0, sum_e = 0.0, rel = 0.0;
  size_t n_rel = 0;
  for (size_t i = 0; i < t.nodes.size(); ++i)
    for (int k = 0; k < W; ++k) {
      if (t.nodes[i].empty(k)) continue;
      const double e = t.nodes[i].box(k).area(), q = t.qnodes[i].box(k).area();
      sum_q += q;
      sum_e += e;
      if (e > 0.0) {
        rel += q / e - 1.0;
        ++n_rel;
      }
    }
  s.grid_area_ratio = sum_e > 0.0 ? sum_q / sum_e : 1.0;
  s.grid_mean_area_increase = n_rel > 0 ? rel / double(n_rel) : 0.0;
  return s;
}
template LayoutStats wide_stats<4>(const WideTree<4>&, float, float);
template LayoutStats wide_stats<8>(const WideTree<8>&, float, float);

LayoutStats binary_layout_stats(const Tree& t, float ct, float ci) {
  LayoutStats s;
  s.sah = sah_cost(t, ct, ci);
  s.memory_bytes = tree_memory_bytes(t);
  s.inner_bytes = t.nodes.size() * sizeof(Node);
  s.leaf_bytes = s.memory_bytes - s.inner_bytes;
  for (const Node& n : t.nodes) (n.is_leaf() ? s.leaves : s.nodes)++;
  s.fill_rate = t.nodes.empty() ? 0.0 : 1.0;
  return s;
}

}  // namespace bvhlab
