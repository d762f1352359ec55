// The SSE kernel: four child boxes per instruction (an 8-wide node as two halves), for
// every x86-64 CPU with SSE4.1. The lane arithmetic is intersect_box's: (plane - org) *
// inv_dir, then maxps(n, tn) / minps(f, far), which pick their first operand only when
// the comparison holds, so a NaN distance leaves the running value alone exactly as the
// scalar `n > tn ? n : tn` does; no fused multiply-add.
#include <immintrin.h>

#include "traversal/intersect.hpp"
#include "traversal/traverse_wide.hpp"

#pragma GCC push_options
#pragma GCC target("sse4.1")

#include "traversal/detail/wide_loop.hpp"

namespace bvhlab::simd {
namespace {

struct SseBox {
  struct RayState {
    __m128 org[3], inv[3], tmin;
    int near_lo[3];  // 1: the near plane is the box's min on that axis
    explicit RayState(const RayPrecomp& r) {
      for (int a = 0; a < 3; ++a) {
        org[a] = _mm_set1_ps(r.org[a]);
        inv[a] = _mm_set1_ps(r.inv_dir[a]);
        near_lo[a] = r.near_off[a] == 0;
      }
      tmin = _mm_set1_ps(r.tmin);
    }
  };
  template <int W>
  uint32_t test(const WideNode<W>& n, const RayState& rs, float cull, float* tnear) const {
    const __m128 scale = _mm_set1_ps(kBoxFarScale);
    const __m128 vcull = _mm_set1_ps(cull);
    uint32_t mask = 0;
    for (int h = 0; h < W; h += 4) {
      __m128 tn = rs.tmin, box_far = _mm_set1_ps(__builtin_inff());
      for (int a = 0; a < 3; ++a) {
        const __m128 lo = _mm_load_ps(n.lo[a] + h), hi = _mm_load_ps(n.hi[a] + h);
        const __m128 nd = _mm_mul_ps(_mm_sub_ps(rs.near_lo[a] ? lo : hi, rs.org[a]), rs.inv[a]);
        const __m128 fd = _mm_mul_ps(_mm_sub_ps(rs.near_lo[a] ? hi : lo, rs.org[a]), rs.inv[a]);
        tn = _mm_max_ps(nd, tn);
        box_far = _mm_min_ps(fd, box_far);
      }
      box_far = _mm_mul_ps(box_far, scale);
      const __m128 tf = _mm_min_ps(box_far, vcull);
      _mm_store_ps(tnear + h, tn);
      mask |= uint32_t(_mm_movemask_ps(_mm_cmple_ps(tn, tf))) << h;
    }
    return mask;
  }
};

}  // namespace

void trace_sse4_4(const WideView<4>& v, const Ray* rays, size_t n, Query q, Hit* hits, RayCounters* c) {
  wide_trace_batch<4, SseBox>(v, rays, n, q, hits, c);
}
void trace_sse4_8(const WideView<8>& v, const Ray* rays, size_t n, Query q, Hit* hits, RayCounters* c) {
  wide_trace_batch<8, SseBox>(v, rays, n, q, hits, c);
}

}  // namespace bvhlab::simd

#pragma GCC pop_options
