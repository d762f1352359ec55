// The box test of the wide kernels, written once over a lane policy L (a float, or an
// SSE, AVX2 or AVX-512 register of floats) that each kernel file defines in its
// anonymous namespace after its `#pragma GCC target`; see wide_loop.hpp for why. The
// arithmetic is intersect_box's, lane by lane: (plane - org) * inv_dir per slab, then
// L::max(n, tn) and L::min(f, far), which take their first operand only when the
// comparison holds (as maxps/minps do), so a NaN distance leaves the running value alone
// exactly as the scalar `n > tn ? n : tn`; no fused multiply-add.
//
// L provides: V, N (lanes), set1, load (aligned), sub, mul, max, min, store,
// le_mask(a, b): bit i set where a[i] <= b[i] (false on NaN); and the leaf test: kPacks
// (whether it tests packs of four) and leaf<AnyHit>(pack, count, ray, best).
// No include guard: each kernel file includes it once.

namespace {

template <class L, int W>
struct LaneBox {
  static_assert(W % L::N == 0);
  using V = typename L::V;
  static constexpr bool kPacks = L::kPacks;
  template <bool AnyHit>
  bool leaf(const bvhlab::TrianglePack4& p, uint32_t n, const bvhlab::RayPrecomp& r, bvhlab::Hit& best) const {
    return L::template leaf<AnyHit>(p, n, r, best);
  }
  struct RayState {
    V org[3], inv[3], tmin;
    // Offsets, in floats, of the near and far plane rows of each axis in a node's box
    // block (lo[3][W] then hi[3][W]), fixed per ray by the signs of its direction.
    ptrdiff_t near_at[3], far_at[3];
    explicit RayState(const bvhlab::RayPrecomp& r) {
      for (int a = 0; a < 3; ++a) {
        org[a] = L::set1(r.org[a]);
        inv[a] = L::set1(r.inv_dir[a]);
        near_at[a] = ptrdiff_t((r.near_off[a] == 0 ? 0 : 3) + a) * W;
        far_at[a] = ptrdiff_t((r.near_off[a] == 0 ? 3 : 0) + a) * W;
      }
      tmin = L::set1(r.tmin);
    }
  };
  uint32_t test(const bvhlab::WideNode<W>& n, const RayState& rs, float cull, float* tnear) const {
    const float* rows = &n.lo[0][0];  // lo[3][W] then hi[3][W], contiguous
    const V scale = L::set1(bvhlab::kBoxFarScale), vcull = L::set1(cull);
    uint32_t mask = 0;
    for (int h = 0; h < W; h += L::N) {
      V tn = rs.tmin, box_far = L::set1(__builtin_inff());
      for (int a = 0; a < 3; ++a) {
        const V nd = L::mul(L::sub(L::load(rows + rs.near_at[a] + h), rs.org[a]), rs.inv[a]);
        const V fd = L::mul(L::sub(L::load(rows + rs.far_at[a] + h), rs.org[a]), rs.inv[a]);
        tn = L::max(nd, tn);
        box_far = L::min(fd, box_far);
      }
      const V tf = L::min(L::mul(box_far, scale), vcull);
      L::store(tnear + h, tn);
      mask |= L::le_mask(tn, tf) << h;
    }
    return mask;
  }
};

}  // namespace
