// Four triangles of a TrianglePack4 against one ray with SSE: the watertight test of
// traversal/intersect.hpp (Woop, Benthin, Wald 2013) lane by lane, with the same
// operations in the same order (no fused multiply-add, an IEEE division), so every
// accepted t, u and v has the bits of the scalar test. A lane whose edge function is
// exactly 0, or whose sums are not finite, is handed to the scalar test, which has the
// double-precision fallback. Included after the kernel's target pragma, inside its
// anonymous namespace use; no include guard.
#include <immintrin.h>

namespace {

// Tests lanes [0, count) of `p` (count 1..4) within [tmin, best.t]; updates best by the
// (t, index) rule; returns true once an any-hit query may stop.
template <bool AnyHit>
inline bool test_pack4(const bvhlab::TrianglePack4& p, uint32_t count, const bvhlab::RayPrecomp& r,
                       bvhlab::Hit& best) {
  using namespace bvhlab;
  const int kx = r.kx, ky = r.ky, kz = r.kz;
  const __m128 ox = _mm_set1_ps(r.org[kx]), oy = _mm_set1_ps(r.org[ky]), oz = _mm_set1_ps(r.org[kz]);
  const __m128 sx = _mm_set1_ps(r.sx), sy = _mm_set1_ps(r.sy), sz = _mm_set1_ps(r.sz);
  const __m128 az = _mm_sub_ps(_mm_load_ps(p.v[0 + kz]), oz);
  const __m128 bz = _mm_sub_ps(_mm_load_ps(p.v[3 + kz]), oz);
  const __m128 cz = _mm_sub_ps(_mm_load_ps(p.v[6 + kz]), oz);
  const __m128 ax = _mm_sub_ps(_mm_sub_ps(_mm_load_ps(p.v[0 + kx]), ox), _mm_mul_ps(sx, az));
  const __m128 ay = _mm_sub_ps(_mm_sub_ps(_mm_load_ps(p.v[0 + ky]), oy), _mm_mul_ps(sy, az));
  const __m128 bx = _mm_sub_ps(_mm_sub_ps(_mm_load_ps(p.v[3 + kx]), ox), _mm_mul_ps(sx, bz));
  const __m128 by = _mm_sub_ps(_mm_sub_ps(_mm_load_ps(p.v[3 + ky]), oy), _mm_mul_ps(sy, bz));
  const __m128 cx = _mm_sub_ps(_mm_sub_ps(_mm_load_ps(p.v[6 + kx]), ox), _mm_mul_ps(sx, cz));
  const __m128 cy = _mm_sub_ps(_mm_sub_ps(_mm_load_ps(p.v[6 + ky]), oy), _mm_mul_ps(sy, cz));
  const __m128 u = _mm_sub_ps(_mm_mul_ps(cx, by), _mm_mul_ps(cy, bx));
  const __m128 v = _mm_sub_ps(_mm_mul_ps(ax, cy), _mm_mul_ps(ay, cx));
  const __m128 w = _mm_sub_ps(_mm_mul_ps(bx, ay), _mm_mul_ps(by, ax));
  const __m128 zero = _mm_setzero_ps();
  const int lanes = (1 << count) - 1;
  // Edge functions exactly 0: the scalar test decides (in double).
  const int exact = _mm_movemask_ps(_mm_or_ps(_mm_or_ps(_mm_cmpeq_ps(u, zero), _mm_cmpeq_ps(v, zero)),
                                              _mm_cmpeq_ps(w, zero))) & lanes;
  const __m128 any_neg = _mm_or_ps(_mm_or_ps(_mm_cmplt_ps(u, zero), _mm_cmplt_ps(v, zero)), _mm_cmplt_ps(w, zero));
  const __m128 any_pos = _mm_or_ps(_mm_or_ps(_mm_cmpgt_ps(u, zero), _mm_cmpgt_ps(v, zero)), _mm_cmpgt_ps(w, zero));
  int live = lanes & ~exact & ~_mm_movemask_ps(_mm_and_ps(any_neg, any_pos));
  int fallback = exact;
  if (live) {
    const __m128 det = _mm_add_ps(_mm_add_ps(u, v), w);
    const __m128 tt = _mm_add_ps(_mm_add_ps(_mm_mul_ps(u, _mm_mul_ps(sz, az)), _mm_mul_ps(v, _mm_mul_ps(sz, bz))),
                                 _mm_mul_ps(w, _mm_mul_ps(sz, cz)));
    const __m128 abs_mask = _mm_castsi128_ps(_mm_set1_epi32(0x7fffffff));
    const __m128 inf = _mm_set1_ps(__builtin_inff());
    const int finite = _mm_movemask_ps(_mm_and_ps(_mm_cmplt_ps(_mm_and_ps(tt, abs_mask), inf),
                                                  _mm_cmplt_ps(_mm_and_ps(det, abs_mask), inf)));
    fallback |= live & ~finite;
    live &= finite;
    if (live) {
      const __m128 inv_det = _mm_div_ps(_mm_set1_ps(1.f), det);
      const __m128 t = _mm_mul_ps(tt, inv_det);
      live &= _mm_movemask_ps(_mm_and_ps(_mm_cmpge_ps(t, _mm_set1_ps(r.tmin)), _mm_cmple_ps(t, _mm_set1_ps(best.t))));
      if (live) {
        alignas(16) float ts[4], us[4], vs[4];
        _mm_store_ps(ts, t);
        _mm_store_ps(us, _mm_mul_ps(v, inv_det));
        _mm_store_ps(vs, _mm_mul_ps(w, inv_det));
        for (int m = live; m; m &= m - 1) {
          const int k = __builtin_ctz(m);
          if (closer(ts[k], p.id[k], best)) {
            best = Hit{p.id[k], ts[k], us[k], vs[k]};
            if constexpr (AnyHit) return true;
          }
        }
      }
    }
  }
  for (int m = fallback; m; m &= m - 1) {
    const int k = __builtin_ctz(m);
    const Triangle tri{{p.v[0][k], p.v[1][k], p.v[2][k]}, {p.v[3][k], p.v[4][k], p.v[5][k]},
                       {p.v[6][k], p.v[7][k], p.v[8][k]}};
    float t, uu, vv;
    if (intersect_triangle(r, tri, best.t, t, uu, vv) && closer(t, p.id[k], best)) {
      best = Hit{p.id[k], t, uu, vv};
      if constexpr (AnyHit) return true;
    }
  }
  return false;
}

}  // namespace
