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
#include "traversal/detail/simd_lanes.hpp"

namespace bvhlab::simd {
namespace {

struct SseMask {
  static uint32_t le(__m128 a, __m128 b) { return uint32_t(_mm_movemask_ps(_mm_cmple_ps(a, b))); }
};
template <int W>
using SseBox = LaneBox<SimdLanes<128, SseMask>, W>;

}  // namespace

void trace_sse4_4(const WideView<4>& v, const Ray* rays, size_t n, Query q, Hit* hits, RayCounters* c) {
  wide_trace_batch<4, SseBox<4>>(v, rays, n, q, hits, c);
}
void trace_sse4_8(const WideView<8>& v, const Ray* rays, size_t n, Query q, Hit* hits, RayCounters* c) {
  wide_trace_batch<8, SseBox<8>>(v, rays, n, q, hits, c);
}

}  // namespace bvhlab::simd

#pragma GCC pop_options
