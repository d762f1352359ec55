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

namespace bvhlab::simd {
namespace {

template <int W>
using SseBox = LaneBox<Lanes4, W, Pack4Leaf>;

}  // namespace

void trace_sse4_4(const WideView<4>& v, const Ray* rays, size_t n, Query q, Hit* hits, RayCounters* c) {
  wide_trace_batch<4, SseBox<4>>(v, rays, n, q, hits, c);
}
void trace_sse4_8(const WideView<8>& v, const Ray* rays, size_t n, Query q, Hit* hits, RayCounters* c) {
  wide_trace_batch<8, SseBox<8>>(v, rays, n, q, hits, c);
}

}  // namespace bvhlab::simd

#undef BVHLAB_SIMD_TARGET_REGION
#pragma GCC pop_options
