// The AVX2 kernel: the eight child boxes of a node in one 256-bit register per slab
// plane, triangles four at a time. target("avx2,fma"): -ffp-contract=off keeps GCC from
// fusing anything itself; the one explicit fused multiply-add decodes quantized planes,
// where it gives the bits of the separate operations (simd_lanes.hpp, QBytes8).
#include "core/simd.hpp"  // before the pragma: its shared copies are the portable ones
#include "traversal/intersect.hpp"
#include "traversal/traverse_wide.hpp"

#pragma GCC push_options
#pragma GCC target("avx2,fma")
#define BVHLAB_SIMD_TARGET_REGION

#include "traversal/detail/tri4_sse.hpp"
#include "traversal/detail/wide_lanes.hpp"
#include "traversal/detail/wide_loop.hpp"
#include "traversal/detail/simd_lanes.hpp"

namespace bvhlab::simd {
namespace {

struct Avx2Mask {
  static uint32_t le(__m256 a, __m256 b) { return uint32_t(_mm256_movemask_ps(_mm256_cmp_ps(a, b, _CMP_LE_OQ))); }
};

}  // namespace

void trace_avx2_8(const WideView<8>& v, const Ray* rays, size_t n, Query q, Hit* hits, RayCounters* c) {
  if (v.qnodes) wide_trace_batch<8, QuantBox<Lanes8<Avx2Mask>, 8, Pack4Leaf, QBytes8>>(v, rays, n, q, hits, c);
  else wide_trace_batch<8, LaneBox<Lanes8<Avx2Mask>, 8, Pack4Leaf>>(v, rays, n, q, hits, c);
}

}  // namespace bvhlab::simd

#undef BVHLAB_SIMD_TARGET_REGION
#pragma GCC pop_options
