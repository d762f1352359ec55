// Quantized wide trees: see quantize.hpp. The grid follows Ylitie, Karras & Laine 2017
// (HPG), section 3.2: per node an origin, a power-of-two cell per axis and 8-bit child
// planes rounded outward; the child addressing by two bases is theirs too. Registered
// as the layouts bvh4q and bvh8q.
#include "layouts/quantize.hpp"

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>

#include "core/error.hpp"
#include "layouts/layout.hpp"

namespace bvhlab {

namespace {

constexpr int kMinExp = -126, kMaxExp = 127;  // normal cells only: q * cell is exact
constexpr uint32_t kMaxLeafPacks = 7, kMaxFirstPack = 31;

float cell_of(int e) { return std::bit_cast<float>(uint32_t(e + 127) << 23); }
// The kernels' decoding, in the same float operations (core/wide_tree.hpp).
float decode(float origin, int q, int e) { return origin + float(q) * cell_of(e); }

// The smallest cell whose grid of 255 cells from lo reaches hi in float arithmetic.
int exponent_for(float lo, float hi) {
  if (!(hi > lo)) return kMinExp;
  int e = 0;
  std::frexp((double(hi) - double(lo)) / 255.0, &e);  // 2^(e-1) <= extent / 255 < 2^e
  e = std::clamp(e - 1, kMinExp, kMaxExp);
  while (e < kMaxExp && decode(lo, 255, e) < hi) ++e;
  while (e > kMinExp && decode(lo, 255, e - 1) >= hi) --e;
  return e;
}

// The largest grid plane at or below x, and the smallest at or above it.
uint8_t quantize_down(float x, float origin, int e) {
  int q = int(std::clamp(std::floor((double(x) - double(origin)) / double(cell_of(e))), 0.0, 255.0));
  while (q > 0 && decode(origin, q, e) > x) --q;
  while (q < 255 && decode(origin, q + 1, e) <= x) ++q;
  BVHLAB_CHECK(decode(origin, q, e) <= x);
  return uint8_t(q);
}
uint8_t quantize_up(float x, float origin, int e) {
  int q = int(std::clamp(std::ceil((double(x) - double(origin)) / double(cell_of(e))), 0.0, 255.0));
  while (q < 255 && decode(origin, q, e) < x) ++q;
  while (q > 0 && decode(origin, q - 1, e) >= x) --q;
  BVHLAB_CHECK(decode(origin, q, e) >= x);
  return uint8_t(q);
}

// The grid of a node over its used children's exact boxes.
template <int W>
void encode_boxes(const WideNode<W>& n, QuantNode<W>& q) {
  Aabb all;
  for (int s = 0; s < W; ++s)
    if (!q.empty(s)) all.extend(n.box(s));
  for (int a = 0; a < 3; ++a) {
    const float lo = (&all.min.x)[a], hi = (&all.max.x)[a];
    const int e = exponent_for(lo, hi);
    q.origin[a] = lo;
    q.exp[a] = int8_t(e);
    for (int s = 0; s < W; ++s) {
      if (q.empty(s)) {
        q.qlo[a][s] = q.qhi[a][s] = 0;
        continue;
      }
      q.qlo[a][s] = quantize_down(n.lo[a][s], lo, e);
      q.qhi[a][s] = quantize_up(n.hi[a][s], lo, e);
    }
  }
}

Aabb intersect(const Aabb& a, const Aabb& b) {
  return {{std::max(a.min.x, b.min.x), std::max(a.min.y, b.min.y), std::max(a.min.z, b.min.z)},
          {std::min(a.max.x, b.max.x), std::min(a.max.y, b.max.y), std::min(a.max.z, b.max.z)}};
}

template <int W>
struct Emitter {
  const WideTree<W>& src;
  const Scene& scene;
  WideTree<W>& out;

  // A slot to place: a node of the source tree, or the triangles [first, first + count)
  // of its refs (a leaf, or a piece of one).
  struct Item {
    uint32_t node = kEmptySlot;
    uint32_t first = 0, count = 0;
    Aabb box;
  };
  struct Slots {
    std::array<Item, W> item;
    int n = 0;
  };

  Slots of_node(uint32_t i) const {
    Slots out_slots;
    const WideNode<W>& n = src.nodes[i];
    for (int s = 0; s < W; ++s) {
      if (n.empty(s)) continue;
      Item it;
      it.box = n.box(s);
      if (n.is_leaf(s)) {
        it.first = n.child[s];
        it.count = n.count[s];
      } else {
        it.node = n.child[s];
      }
      out_slots.item[size_t(out_slots.n++)] = it;
    }
    return out_slots;
  }

  // A leaf too big (or too far) for its node, as a node of at most W pieces in order:
  // leaves of at most 28 triangles whose packs the node addresses (at most 128
  // triangles in all at 8 wide, 112 at 4 wide), or, for more, smaller pieces that are
  // split again.
  Slots pieces(const Item& leaf) const {
    Slots out_slots;
    const uint32_t per = (leaf.count + W - 1) / W;
    const uint32_t part = std::max(4u, (per + 3) / 4 * 4);
    for (uint32_t at = 0; at < leaf.count; at += part) {
      Item it;
      it.first = leaf.first + at;
      it.count = std::min(part, leaf.count - at);
      Aabb b;
      for (uint32_t k = it.first; k < it.first + it.count; ++k) b.extend(scene.triangles[src.refs[k]].bounds());
      it.box = intersect(b, leaf.box);  // a split triangle's part lies within the leaf's box
      out_slots.item[size_t(out_slots.n++)] = it;
    }
    BVHLAB_CHECK_LE(out_slots.n, W);
    return out_slots;
  }

  void run() {
    struct Work {
      uint32_t idx;
      Slots slots;
    };
    std::vector<Work> stack;
    auto new_node = [&] {
      out.nodes.emplace_back();
      out.qnodes.emplace_back();
      return uint32_t(out.nodes.size() - 1);
    };
    stack.push_back({new_node(), of_node(0)});
    while (!stack.empty()) {
      const Work w = stack.back();
      stack.pop_back();
      enum Kind { Inner, Piece, Leaf };
      std::array<Kind, W> kind{};
      std::array<uint32_t, W> first_pack{};
      uint32_t packs = 0;
      for (int s = 0; s < w.slots.n; ++s) {
        const Item& it = w.slots.item[size_t(s)];
        const uint32_t p = (it.count + 3) / 4;
        if (it.node != kEmptySlot) kind[size_t(s)] = Inner;
        else if (p <= kMaxLeafPacks && packs <= kMaxFirstPack) {
          kind[size_t(s)] = Leaf;
          first_pack[size_t(s)] = packs;
          packs += p;
        } else {
          kind[size_t(s)] = Piece;
        }
      }
      WideNode<W> en;
      en.clear();
      QuantNode<W> qn{};
      for (int s = 0; s < W; ++s) qn.meta[s] = QuantNode<W>::kEmptyMeta;
      qn.child_base = uint32_t(out.nodes.size());
      qn.leaf_base = uint32_t(out.refs.size());
      std::array<uint32_t, W> child{};
      uint32_t inner_k = 0;
      for (int s = 0; s < w.slots.n; ++s) {
        const Item& it = w.slots.item[size_t(s)];
        en.set_box(s, it.box);
        if (kind[size_t(s)] == Leaf) {
          en.child[s] = qn.leaf_base + 4 * first_pack[size_t(s)];
          en.count[s] = it.count;
          qn.meta[s] = uint8_t(((it.count + 3) / 4 - 1) << 5 | first_pack[size_t(s)]);
          out.refs.insert(out.refs.end(), src.refs.begin() + it.first, src.refs.begin() + it.first + it.count);
          out.refs.resize((out.refs.size() + 3) / 4 * 4, kEmptySlot);
        } else {
          child[size_t(s)] = new_node();
          en.child[s] = child[size_t(s)];
          qn.inner |= uint8_t(1u << s);
          qn.meta[s] = uint8_t(inner_k++);
        }
      }
      encode_boxes(en, qn);
      out.nodes[w.idx] = en;
      out.qnodes[w.idx] = qn;
      for (int s = w.slots.n; s-- > 0;) {  // first slot first
        const Item& it = w.slots.item[size_t(s)];
        if (kind[size_t(s)] == Inner) stack.push_back({child[size_t(s)], of_node(it.node)});
        else if (kind[size_t(s)] == Piece) stack.push_back({child[size_t(s)], pieces(it)});
      }
    }
  }
};

std::vector<Param<QuantizeConfig>> quantize_params() {
  std::vector<Param<QuantizeConfig>> ps = nested_params(&QuantizeConfig::collapse, collapse_params(false));
  ps.push_back(choice_param(&QuantizeConfig::index_leaves, "leaf",
                            std::vector<std::pair<std::string, bool>>{{"pack", false}, {"index", true}},
                            "pack: the triangles copied in leaf order, four side by side (40 bytes a slot); index: "
                            "triangle indices alone, the triangles read from the scene (4 bytes a slot)"));
  return ps;
}

// `shared`: the choice keys whose variants the tests check through another layout
// (LayoutProperties::shared_keys): the collapse through bvh4/bvh8, and bvh4q's leaf=index
// through bvh8q's (the leaf code does not depend on the width).
template <int W>
LayoutEntry quantized_entry(const char* name, const char* summary, std::vector<std::string> shared) {
  return layout_entry<QuantizeConfig>(
      name, uint32_t(W), summary, quantize_params(),
      [](const Tree& tree, const Scene& scene, const QuantizeConfig& cfg, Executor& exec) -> AnyWideTree {
        return quantized_wide<W>(tree, scene, cfg, exec);
      },
      [](const QuantizeConfig& cfg) { return std::string(to_string(cfg.collapse.collapse)); },
      LayoutProperties{false, false, {}, std::move(shared)});
}

BVHLAB_REGISTER_LAYOUT(quantized_entry<4>("bvh4q",
                                          "bvh4 with child boxes as 8-bit offsets on a per-node grid (64-byte nodes, "
                                          "SSE kernel)",
                                          {"collapse", "leaf"}));
BVHLAB_REGISTER_LAYOUT(quantized_entry<8>("bvh8q",
                                          "bvh8 with child boxes as 8-bit offsets on a per-node grid (80-byte nodes, "
                                          "AVX2 / AVX-512 kernels)",
                                          {"collapse"}));

}  // namespace

template <int W>
WideTree<W> quantize_wide(const WideTree<W>& exact, const Scene& scene, bool index_leaves) {
  BVHLAB_CHECK_EQ(exact.pack, 4u);
  WideTree<W> out;
  out.pack = 4;
  out.spatial_splits = exact.spatial_splits;
  out.bounds = exact.bounds;
  out.index_leaves = index_leaves;
  out.quantize = true;
  if (exact.nodes.empty()) return out;
  Emitter<W>{exact, scene, out}.run();
  if (index_leaves) {
    std::vector<bool> seen(scene.triangle_count(), false);
    for (uint32_t id : out.refs)
      if (id != kEmptySlot && !seen[id]) {
        seen[id] = true;
        ++out.index_triangles;
      }
  }
  return out;
}

template <int W>
WideTree<W> quantized_wide(const Tree& tree, const Scene& scene, const QuantizeConfig& cfg, Executor& exec) {
  CollapseConfig c = cfg.collapse;
  c.pack = 4;
  return quantize_wide<W>(collapse_wide<W>(tree, c, exec), scene, cfg.index_leaves);
}

template WideTree<4> quantize_wide<4>(const WideTree<4>&, const Scene&, bool);
template WideTree<8> quantize_wide<8>(const WideTree<8>&, const Scene&, bool);
template WideTree<4> quantized_wide<4>(const Tree&, const Scene&, const QuantizeConfig&, Executor&);
template WideTree<8> quantized_wide<8>(const Tree&, const Scene&, const QuantizeConfig&, Executor&);

}  // namespace bvhlab
