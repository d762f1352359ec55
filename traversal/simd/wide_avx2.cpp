// The AVX2 kernel: the eight child boxes of a node in one 256-bit register per slab
// plane. Lane arithmetic as in wide_sse4.cpp (the order and NaN rule of intersect_box;
// no fused multiply-add, which target("avx2") does not enable).
#include <immintrin.h>

#include "traversal/intersect.hpp"
#include "traversal/traverse_wide.hpp"

#pragma GCC push_options
#pragma GCC target("avx2")

#include "traversal/detail/wide_loop.hpp"

namespace bvhlab::simd {
namespace {

struct Avx2Box {
  struct RayState {
    __m256 org[3], inv[3], tmin;
    int near_lo[3];
    explicit RayState(const RayPrecomp& r) {
      for (int a = 0; a < 3; ++a) {
        org[a] = _mm256_set1_ps(r.org[a]);
        inv[a] = _mm256_set1_ps(r.inv_dir[a]);
        near_lo[a] = r.near_off[a] == 0;
      }
      tmin = _mm256_set1_ps(r.tmin);
    }
  };
  uint32_t test(const WideNode<8>& n, const RayState& rs, float cull, float* tnear) const {
    __m256 tn = rs.tmin, box_far = _mm256_set1_ps(__builtin_inff());
    for (int a = 0; a < 3; ++a) {
      const __m256 lo = _mm256_load_ps(n.lo[a]), hi = _mm256_load_ps(n.hi[a]);
      const __m256 nd = _mm256_mul_ps(_mm256_sub_ps(rs.near_lo[a] ? lo : hi, rs.org[a]), rs.inv[a]);
      const __m256 fd = _mm256_mul_ps(_mm256_sub_ps(rs.near_lo[a] ? hi : lo, rs.org[a]), rs.inv[a]);
      tn = _mm256_max_ps(nd, tn);
      box_far = _mm256_min_ps(fd, box_far);
    }
    box_far = _mm256_mul_ps(box_far, _mm256_set1_ps(kBoxFarScale));
    const __m256 tf = _mm256_min_ps(box_far, _mm256_set1_ps(cull));
    _mm256_store_ps(tnear, tn);
    return uint32_t(_mm256_movemask_ps(_mm256_cmp_ps(tn, tf, _CMP_LE_OQ)));
  }
};

}  // namespace

void trace_avx2_8(const WideView<8>& v, const Ray* rays, size_t n, Query q, Hit* hits, RayCounters* c) {
  wide_trace_batch<8, Avx2Box>(v, rays, n, q, hits, c);
}

}  // namespace bvhlab::simd

#pragma GCC pop_options
