// Collapse of a binary tree to a wide one: greedy (Wald, Benthin, Boulos 2008, "Getting
// rid of packets", section 3) and SAH-optimal by dynamic programming (Ylitie, Karras,
// Laine 2017, "Efficient incoherent ray traversal on GPUs through compressed wide BVHs",
// HPG, section 4.1). See collapse_wide.hpp for the rules and docs/layouts.md for the
// cost that the SAH collapse minimizes.
//
// Both are serial walks of the binary tree with every tie broken by position (the first
// of equal children, the smaller left share of equal splits), so the wide tree is a pure
// function of the binary tree and the config: the same bytes at any thread count.
#include "builders/collapse_wide.hpp"

#include <algorithm>
#include <limits>
#include <utility>

#include "core/error.hpp"

namespace bvhlab {

namespace {

std::vector<Param<LayoutConfig>> layout_params() {
  return {choice_param(&LayoutConfig::collapse, "collapse",
                       std::vector<std::pair<std::string, Collapse>>{{"sah", Collapse::Sah}, {"greedy", Collapse::Greedy}},
                       "sah: SAH-optimal by dynamic programming (Ylitie et al. 2017); greedy: open the largest child "
                       "(Wald et al. 2008)"),
          integer_param(&LayoutConfig::max_leaf_size, "max_leaf_size", uint32_t(1), uint32_t(255),
                        "sah: the largest leaf that merging a subtree may make (binary leaves stay whole)"),
          number_param(&LayoutConfig::ct, "ct", 0.f, 1e6f, "sah: cost of a wide-node visit"),
          number_param(&LayoutConfig::ci, "ci", 0.f, 1e6f, "sah: cost of one triangle test")};
}

uint32_t width_of(const std::string& name) {
  if (name == "bvh2") return 2;
  if (name == "bvh4") return 4;
  if (name == "bvh8") return 8;
  return 0;
}

// Emits the wide tree top-down from the slots each binary node resolves to; `slots_of`
// gives, for a binary inner node that becomes a wide node, the binary nodes of its
// children in order (each a leaf or another wide node, as `is_leaf_slot` says).
template <int W, class SlotsOf, class IsLeafSlot>
WideTree<W> emit(const Tree& tree, SlotsOf&& slots_of, IsLeafSlot&& is_leaf_slot) {
  WideTree<W> out;
  if (tree.nodes.empty()) return out;
  out.bounds = tree.nodes[0].bounds;
  out.refs.reserve(tree.refs.size());
  // Appends every reference under binary node b, left to right.
  std::vector<uint32_t> walk;
  auto gather = [&](uint32_t b) {
    walk.assign(1, b);
    while (!walk.empty()) {
      const Node& n = tree.nodes[walk.back()];
      walk.pop_back();
      if (n.is_leaf()) {
        out.refs.insert(out.refs.end(), tree.refs.begin() + n.first, tree.refs.begin() + n.first + n.count);
      } else {
        walk.push_back(n.first + 1);
        walk.push_back(n.first);
      }
    }
  };
  struct Todo {
    uint32_t wide;
    uint32_t binary;
  };
  std::vector<Todo> todo;
  out.nodes.emplace_back();
  out.nodes[0].clear();
  if (is_leaf_slot(0u)) {  // a root leaf: a wide root with that one leaf
    out.nodes[0].set_box(0, tree.nodes[0].bounds);
    out.nodes[0].child[0] = 0;
    gather(0);
    out.nodes[0].count[0] = uint32_t(out.refs.size());
    return out;
  }
  todo.push_back({0, 0});
  std::vector<uint32_t> slots;
  while (!todo.empty()) {
    const Todo t = todo.back();
    todo.pop_back();
    slots.clear();
    slots_of(t.binary, slots);
    BVHLAB_CHECK_LE(slots.size(), size_t(W));
    std::vector<Todo> children;
    for (size_t s = 0; s < slots.size(); ++s) {
      const uint32_t b = slots[s];
      WideNode<W>& wn = out.nodes[t.wide];
      wn.set_box(int(s), tree.nodes[b].bounds);
      if (is_leaf_slot(b)) {
        const size_t first = out.refs.size();
        gather(b);
        wn.child[s] = uint32_t(first);
        wn.count[s] = uint32_t(out.refs.size() - first);
      } else {
        const uint32_t idx = uint32_t(out.nodes.size());
        out.nodes.emplace_back();
        out.nodes.back().clear();
        out.nodes[t.wide].child[s] = idx;
        out.nodes[t.wide].count[s] = 0;
        children.push_back({idx, b});
      }
    }
    // Depth first, first slot first.
    for (auto it = children.rbegin(); it != children.rend(); ++it) todo.push_back(*it);
  }
  return out;
}

template <int W>
WideTree<W> collapse_greedy(const Tree& tree) {
  auto slots_of = [&](uint32_t b, std::vector<uint32_t>& slots) {
    const Node& n = tree.nodes[b];
    slots.push_back(n.first);
    slots.push_back(n.first + 1);
    while (slots.size() < size_t(W)) {
      // The inner child of largest area; the first of equal ones.
      size_t best = slots.size();
      double best_area = -1.0;
      for (size_t s = 0; s < slots.size(); ++s) {
        const Node& c = tree.nodes[slots[s]];
        if (c.is_leaf()) continue;
        const double a = c.bounds.area();
        if (a > best_area) { best_area = a; best = s; }
      }
      if (best == slots.size()) break;
      const uint32_t open = slots[best];
      slots[best] = tree.nodes[open].first;
      slots.insert(slots.begin() + std::ptrdiff_t(best) + 1, tree.nodes[open].first + 1);
    }
  };
  return emit<W>(tree, slots_of, [&](uint32_t b) { return tree.nodes[b].is_leaf(); });
}

// Ylitie et al. 2017, eq. 1-3, with i the number of wide-tree roots binary node n may
// become (1..W): cost(n, 1) = min(leaf, wide node of n's subtree), cost(n, i) = min(
// cost(n, i-1), best split of i roots between n's two children). Areas unnormalized:
// the argmins are the same as with root-normalized ones.
template <int W>
WideTree<W> collapse_sah(const Tree& tree, const LayoutConfig& cfg) {
  const size_t n_nodes = tree.nodes.size();
  constexpr double kInf = std::numeric_limits<double>::infinity();
  std::vector<double> cost(n_nodes * W);
  std::vector<uint8_t> split(n_nodes * W, 0);  // [n*W + i-1], i >= 2: roots given to the left child; 0: as i-1
  std::vector<uint8_t> node_split(n_nodes, 0);  // the wide node made from n: W roots, this many to the left
  std::vector<uint8_t> leaf(n_nodes, 0);        // cost(n, 1) is the leaf
  std::vector<uint64_t> refs(n_nodes, 0);
  double dist[W + 1];
  uint8_t arg[W + 1];
  // A child's index is above its parent's (docs/tree-format.md), so a reverse sweep is
  // bottom-up.
  for (size_t k = n_nodes; k-- > 0;) {
    const Node& n = tree.nodes[k];
    const double area = n.bounds.area();
    double* c = &cost[k * W];
    if (n.is_leaf()) {
      refs[k] = n.count;
      leaf[k] = 1;
      for (int i = 0; i < W; ++i) c[i] = double(cfg.ci) * area * n.count;
      continue;
    }
    const uint32_t l = n.first, r = n.first + 1;
    refs[k] = refs[l] + refs[r];
    const double* cl = &cost[size_t(l) * W];
    const double* cr = &cost[size_t(r) * W];
    for (int i = 2; i <= W; ++i) {
      dist[i] = kInf;
      arg[i] = 1;
      for (int j = 1; j < i; ++j) {
        const double d = cl[j - 1] + cr[i - j - 1];
        if (d < dist[i]) { dist[i] = d; arg[i] = uint8_t(j); }
      }
    }
    const double as_node = double(cfg.ct) * area + dist[W];
    const double as_leaf = refs[k] <= cfg.max_leaf_size ? double(cfg.ci) * area * double(refs[k]) : kInf;
    leaf[k] = as_leaf <= as_node;
    node_split[k] = arg[W];
    c[0] = std::min(as_leaf, as_node);
    for (int i = 2; i <= W; ++i) {
      if (dist[i] < c[i - 2]) {
        c[i - 1] = dist[i];
        split[k * W + i - 1] = arg[i];
      } else {
        c[i - 1] = c[i - 2];
      }
    }
  }
  // The roots that binary node b gives when it may give at most i of them.
  auto roots = [&](auto&& self, uint32_t b, int i, std::vector<uint32_t>& out) -> void {
    const Node& n = tree.nodes[b];
    if (!n.is_leaf())
      while (i > 1 && split[size_t(b) * W + i - 1] == 0) --i;
    if (i == 1 || n.is_leaf()) {
      out.push_back(b);
      return;
    }
    const int j = split[size_t(b) * W + i - 1];
    self(self, n.first, j, out);
    self(self, n.first + 1, i - j, out);
  };
  auto slots_of = [&](uint32_t b, std::vector<uint32_t>& slots) {
    const Node& n = tree.nodes[b];
    const int j = node_split[b];
    roots(roots, n.first, j, slots);
    roots(roots, n.first + 1, W - j, slots);
  };
  return emit<W>(tree, slots_of, [&](uint32_t b) { return leaf[b] != 0; });
}

}  // namespace

Layout Layout::parse(const std::string& text) {
  const auto colon = text.find(':');
  const std::string name = colon == std::string::npos ? text : text.substr(0, colon);
  const uint32_t width = width_of(name);
  if (width == 0) throw InputError("layout '" + text + "': unknown layout '" + name + "'; layouts: bvh2, bvh4, bvh8");
  Layout l;
  l.name = name;
  ParamReader r("layout " + name,
                colon == std::string::npos ? std::map<std::string, std::string>{}
                                           : split_key_values(text.substr(colon + 1), "layout " + name));
  if (width == 2) {
    r.finish({});
  } else {
    l.config = read_params(layout_params(), r);
  }
  l.config.width = width;
  l.resolved = nlohmann::ordered_json{{"name", name}, {"width", width}};
  for (auto& [k, v] : r.resolved().items()) l.resolved[k] = v;
  return l;
}

std::string Layout::text() const {
  std::string s = name;
  const char* sep = ":";
  for (auto& [k, v] : resolved.items()) {
    if (k == "name" || k == "width") continue;
    s += sep + k + "=" + (v.is_string() ? v.get<std::string>() : format_number(v.get<double>()));
    sep = ",";
  }
  return s;
}

const std::vector<LayoutInfo>& layout_infos() {
  static const std::vector<LayoutInfo> infos = [] {
    const std::vector<ParamInfo> wide = param_infos(layout_params());
    return std::vector<LayoutInfo>{
        {"bvh2", "the binary tree as built and stored (the tree file's layout)", {}},
        {"bvh4", "4 children per node, child boxes as structure of arrays (SSE kernel)", wide},
        {"bvh8", "8 children per node, child boxes as structure of arrays (AVX2 / AVX-512 kernels)", wide}};
  }();
  return infos;
}

template <int W>
WideTree<W> collapse_wide(const Tree& tree, const LayoutConfig& cfg) {
  return cfg.collapse == Collapse::Greedy ? collapse_greedy<W>(tree) : collapse_sah<W>(tree, cfg);
}
template WideTree<4> collapse_wide<4>(const Tree&, const LayoutConfig&);
template WideTree<8> collapse_wide<8>(const Tree&, const LayoutConfig&);

AnyWideTree collapse_any(const Tree& tree, const LayoutConfig& cfg) {
  if (cfg.width == 4) return collapse_wide<4>(tree, cfg);
  BVHLAB_CHECK_EQ(cfg.width, 8u);
  return collapse_wide<8>(tree, cfg);
}

}  // namespace bvhlab
