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
  static constexpr bool kPacks = Leaf::kPacks;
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

}  // namespace
