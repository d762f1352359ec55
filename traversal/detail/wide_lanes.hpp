// The box test of the wide kernels, written once over a lane policy L of core/simd.hpp
// (Lanes1: one float; Lanes4: SSE; Lanes8 of simd_lanes.hpp: AVX2, AVX-512) and a leaf
// test policy Leaf (ScalarLeaf below, or Pack4Leaf of tri4_sse.hpp), each kernel file
// instantiating it in its anonymous namespace after its `#pragma GCC target`; see
// wide_loop.hpp for why. The arithmetic is intersect_box's, lane by lane:
// (plane - org) * inv_dir per slab, then L::max(n, tn) and L::min(f, far), which take
// their first operand only when the comparison holds (as maxps/minps do), so a NaN
// distance leaves the running value alone exactly as the scalar `n > tn ? n : tn`; no
// fused multiply-add.
//
// L provides (core/simd.hpp): V, N, splat, load (aligned), store (aligned), min, max,
// le_mask, and V's operators - and *. Leaf provides kPacks (whether it tests packs of
// four) and test<AnyHit>(pack, count, ray, best).
// No include guard: each kernel file includes it once.
#include "core/simd.hpp"

namespace {

// The leaf test of the scalar reference: triangle by triangle (wide_loop.hpp's
// test_leaf), never four at a time.
struct ScalarLeaf {
  static constexpr bool kPacks = false;
  template <bool AnyHit>
  static bool test(const bvhlab::TrianglePack4&, uint32_t, const bvhlab::RayPrecomp&, bvhlab::Hit&) {
    return false;
  }
};

template <class L, int W, class Leaf>
struct LaneBox {
  static_assert(W % L::N == 0);
  using V = typename L::V;
  using Node = bvhlab::WideNode<W>;
  static constexpr bool kPacks = Leaf::kPacks;
  static constexpr bool kQuant = false;
  // The node vocabulary of wide_loop.hpp: a node by index, its used and leaf slots as
  // bit masks, and a slot's child (node index or first triangle slot) and count (0 for
  // a node, else its triangle slots).
  static const Node& node(const bvhlab::WideView<W>& v, uint32_t i) { return v.nodes[i]; }
  static uint32_t used(const Node& n) {
    uint32_t m = 0;
    for (int s = 0; s < W; ++s) m |= uint32_t(!n.empty(s)) << s;
    return m;
  }
  static uint32_t leaves(const Node& n) {
    uint32_t m = 0;
    for (int s = 0; s < W; ++s) m |= uint32_t(n.count[s] != 0) << s;
    return m;
  }
  static uint32_t child(const Node& n, int s) { return n.child[s]; }
  static uint32_t count(const Node& n, int s) { return n.count[s]; }
  template <bool AnyHit>
  bool leaf(const bvhlab::TrianglePack4& p, uint32_t n, const bvhlab::RayPrecomp& r, bvhlab::Hit& best) const {
    return Leaf::template test<AnyHit>(p, n, r, best);
  }
  struct RayState {
    V org[3], inv[3], tmin;
    // Offsets, in floats, of the near and far plane rows of each axis in a node's box
    // block (lo[3][W] then hi[3][W]), fixed per ray by the signs of its direction.
    ptrdiff_t near_at[3], far_at[3];
    explicit RayState(const bvhlab::RayPrecomp& r) {
      for (int a = 0; a < 3; ++a) {
        org[a] = L::splat(r.org[a]);
        inv[a] = L::splat(r.inv_dir[a]);
        near_at[a] = ptrdiff_t((r.near_off[a] == 0 ? 0 : 3) + a) * W;
        far_at[a] = ptrdiff_t((r.near_off[a] == 0 ? 3 : 0) + a) * W;
      }
      tmin = L::splat(r.tmin);
    }
  };
  uint32_t test(const bvhlab::WideNode<W>& n, const RayState& rs, float cull, float* tnear) const {
    const float* rows = &n.lo[0][0];  // lo[3][W] then hi[3][W], contiguous
    const V scale = L::splat(bvhlab::kBoxFarScale), vcull = L::splat(cull);
    uint32_t mask = 0;
    for (int h = 0; h < W; h += L::N) {
      V tn = rs.tmin, box_far = L::splat(__builtin_inff());
#pragma GCC unroll 3
      for (int a = 0; a < 3; ++a) {
        const V nd = (L::load(rows + rs.near_at[a] + h) - rs.org[a]) * rs.inv[a];
        const V fd = (L::load(rows + rs.far_at[a] + h) - rs.org[a]) * rs.inv[a];
        tn = L::max(nd, tn);
        box_far = L::min(fd, box_far);
      }
      const V tf = L::min(box_far * scale, vcull);
      L::store(tnear + h, tn);
      mask |= L::le_mask(tn, tf) << h;
    }
    return mask;
  }
};

// The exact boxes one at a time: what a quantized tree's counting compares its grid
// boxes with (wide_loop.hpp, grid_only_entries).
template <int W>
using ExactBoxTest = LaneBox<bvhlab::simd::Lanes1, W, ScalarLeaf>;

// Quantized nodes (core/wide_tree.hpp, QuantNode): each plane decoded as origin +
// float(q) * cell, in the encoder's float operations, then the slab arithmetic of
// LaneBox on the decoded planes, so a child is entered wherever its exact box would
// be. Q decodes N bytes into N planes (plane: origin + float(q) * cell, where the
// product is exact, so a fused multiply-add gives the same bits) and says which of W
// slots are used (used): one byte at a time here (QBytes1), the kernels' own
// instructions elsewhere.
template <class L, int W, class Leaf, class Q>
struct QuantBox {
  static_assert(W % L::N == 0);
  using V = typename L::V;
  using Node = bvhlab::QuantNode<W>;
  static constexpr bool kPacks = Leaf::kPacks;
  static constexpr bool kQuant = true;
  static const Node& node(const bvhlab::WideView<W>& v, uint32_t i) { return v.qnodes[i]; }
  static uint32_t used(const Node& n) { return Q::template used<W>(n.meta); }
  static uint32_t leaves(const Node& n) { return used(n) & ~uint32_t(n.inner); }
  // Without branches: whether a hit child is a node or a leaf is data the predictor
  // cannot learn.
  static uint32_t child(const Node& n, int s) {
    const uint32_t m = n.meta[s], inner = (n.inner >> s) & 1u;
    const uint32_t as_node = n.child_base + m, as_leaf = n.leaf_base + 4u * (m & 31u);
    return inner ? as_node : as_leaf;
  }
  static uint32_t count(const Node& n, int s) {
    return (((n.inner >> s) & 1u) - 1u) & (4u * ((uint32_t(n.meta[s]) >> 5) + 1u));
  }
  template <bool AnyHit>
  bool leaf(const bvhlab::TrianglePack4& p, uint32_t n, const bvhlab::RayPrecomp& r, bvhlab::Hit& best) const {
    return Leaf::template test<AnyHit>(p, n, r, best);
  }
  using RayState = typename LaneBox<L, W, Leaf>::RayState;  // row offsets count bytes here, floats there
  uint32_t test(const Node& n, const RayState& rs, float cull, float* tnear) const {
    const uint8_t* rows = &n.qlo[0][0];  // qlo[3][W] then qhi[3][W], contiguous
    const V scale = L::splat(bvhlab::kBoxFarScale), vcull = L::splat(cull);
    V origin[3], cell[3];
#pragma GCC unroll 3
    for (int a = 0; a < 3; ++a) {
      origin[a] = L::splat(n.origin[a]);
      cell[a] = L::splat(__builtin_bit_cast(float, uint32_t(n.exp[a] + 127) << 23));
    }
    uint32_t mask = 0;
    for (int h = 0; h < W; h += L::N) {
      V tn = rs.tmin, box_far = L::splat(__builtin_inff());
#pragma GCC unroll 3
      for (int a = 0; a < 3; ++a) {
        const V np = Q::plane(rows + rs.near_at[a] + h, origin[a], cell[a]);
        const V fp = Q::plane(rows + rs.far_at[a] + h, origin[a], cell[a]);
        const V nd = (np - rs.org[a]) * rs.inv[a];
        const V fd = (fp - rs.org[a]) * rs.inv[a];
        tn = L::max(nd, tn);
        box_far = L::min(fd, box_far);
      }
      const V tf = L::min(box_far * scale, vcull);
      L::store(tnear + h, tn);
      mask |= L::le_mask(tn, tf) << h;
    }
    return mask & used(n);
  }
};

// One byte, one lane: the scalar kernel's.
struct QBytes1 {
  static float plane(const uint8_t* p, float origin, float cell) { return origin + float(*p) * cell; }
  template <int W>
  static uint32_t used(const uint8_t* meta) {
    uint32_t m = 0;
    for (int s = 0; s < W; ++s) m |= uint32_t(meta[s] != bvhlab::QuantNode<W>::kEmptyMeta) << s;
    return m;
  }
};

}  // namespace
