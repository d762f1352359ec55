// The SSE kernel: four child boxes per instruction (an 8-wide node as two halves) and
// four triangles per test, for every x86-64 CPU with SSE4.1. Its lanes are core's
// Lanes4 (SSE2 instructions, compiled for the baseline and inlined here).
#include "core/simd.hpp"  // before the pragma: its shared copies are the portable ones
#include "traversal/intersect.hpp"
#include "traversal/traverse_wide.hpp"

#pragma GCC push_options
#pragma GCC target("sse4.1")
#define BVHLAB_SIMD_TARGET_REGION

#include "traversal/detail/tri4_sse.hpp"
#include "traversal/detail/wide_lanes.hpp"
#include "traversal/detail/wide_loop.hpp"

#include <smmintrin.h>

namespace bvhlab::simd {
namespace {

template <int W>
using SseBox = LaneBox<Lanes4, W, Pack4Leaf>;

// Quantized planes four at a time (pmovzxbd, cvtdq2ps) and the used slots of a node
// from its meta bytes in one compare.
struct QBytes4 {
  static F4 plane(const uint8_t* p, F4 origin, F4 cell) {
    int32_t x;
    __builtin_memcpy(&x, p, 4);
    return origin + F4(_mm_cvtepi32_ps(_mm_cvtepu8_epi32(_mm_cvtsi32_si128(x)))) * cell;
  }
  template <int W>
  static uint32_t used(const uint8_t* meta) {
    int64_t x = 0;
    __builtin_memcpy(&x, meta, W);
    const __m128i empty = _mm_cmpeq_epi8(_mm_cvtsi64_si128(x), _mm_set1_epi8(-1));
    return ~uint32_t(_mm_movemask_epi8(empty)) & ((1u << W) - 1u);
  }
};

template <int W>
using SseQuantBox = QuantBox<Lanes4, W, Pack4Leaf, QBytes4>;

}  // namespace

void trace_sse4_4(const WideView<4>& v, const Ray* rays, size_t n, Query q, Hit* hits, RayCounters* c) {
  if (v.qnodes) wide_trace_batch<4, SseQuantBox<4>>(v, rays, n, q, hits, c);
  else wide_trace_batch<4, SseBox<4>>(v, rays, n, q, hits, c);
}
void trace_sse4_8(const WideView<8>& v, const Ray* rays, size_t n, Query q, Hit* hits, RayCounters* c) {
  if (v.qnodes) wide_trace_batch<8, SseQuantBox<8>>(v, rays, n, q, hits, c);
  else wide_trace_batch<8, SseBox<8>>(v, rays, n, q, hits, c);
}

}  // namespace bvhlab::simd

#undef BVHLAB_SIMD_TARGET_REGION
#pragma GCC pop_options
