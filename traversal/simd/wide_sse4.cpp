// The SSE kernel: four child boxes per instruction (an 8-wide node as two halves) and
// four triangles per test, for every x86-64 CPU with SSE4.1.
#include <immintrin.h>

#include "traversal/intersect.hpp"
#include "traversal/traverse_wide.hpp"

#pragma GCC push_options
#pragma GCC target("sse4.1")

#include "traversal/detail/tri4_sse.hpp"
#include "traversal/detail/wide_lanes.hpp"
#include "traversal/detail/wide_loop.hpp"

namespace bvhlab::simd {
namespace {

// maxps(a, b) = a > b ? a : b and minps(a, b) = a < b ? a : b, as wide_lanes.hpp needs.
struct SseLanes {
  using V = __m128;
  static constexpr int N = 4;
  static V set1(float x) { return _mm_set1_ps(x); }
  static V load(const float* p) { return _mm_load_ps(p); }
  static V sub(V a, V b) { return _mm_sub_ps(a, b); }
  static V mul(V a, V b) { return _mm_mul_ps(a, b); }
  static V max(V a, V b) { return _mm_max_ps(a, b); }
  static V min(V a, V b) { return _mm_min_ps(a, b); }
  static void store(float* p, V a) { _mm_store_ps(p, a); }
  static uint32_t le_mask(V a, V b) { return uint32_t(_mm_movemask_ps(_mm_cmple_ps(a, b))); }
};

template <int W>
struct SseBox : LaneBox<SseLanes, W> {
  static constexpr bool kPacks = true;
  template <bool AnyHit>
  bool leaf(const TrianglePack4& p, uint32_t n, const RayPrecomp& r, Hit& best) const {
    return test_pack4<AnyHit>(p, n, r, best);
  }
};

}  // namespace

void trace_sse4_4(const WideView<4>& v, const Ray* rays, size_t n, Query q, Hit* hits, RayCounters* c) {
  wide_trace_batch<4, SseBox<4>>(v, rays, n, q, hits, c);
}
void trace_sse4_8(const WideView<8>& v, const Ray* rays, size_t n, Query q, Hit* hits, RayCounters* c) {
  wide_trace_batch<8, SseBox<8>>(v, rays, n, q, hits, c);
}

}  // namespace bvhlab::simd

#pragma GCC pop_options
