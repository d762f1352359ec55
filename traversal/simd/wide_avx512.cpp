// The AVX-512 kernel (AVX-512F + VL): the AVX2 kernel's eight lanes with the box
// comparison written straight into a mask register (no movemask). target("avx512f")
// enables FMA, and GCC then fuses even intrinsics' multiplies and adds unless told not
// to: -ffp-contract=off (CMakeLists.txt) keeps the scalar kernel's bits; the test of
// every kernel against the binary one caught it.
#include "core/simd.hpp"  // before the pragma: its shared copies are the portable ones
#include "traversal/intersect.hpp"
#include "traversal/traverse_wide.hpp"

#pragma GCC push_options
#pragma GCC target("avx512f,avx512vl,fma")
#define BVHLAB_SIMD_TARGET_REGION

#include "traversal/detail/tri4_sse.hpp"
#include "traversal/detail/wide_lanes.hpp"
#include "traversal/detail/wide_loop.hpp"
#include "traversal/detail/simd_lanes.hpp"

namespace bvhlab::simd {
namespace {

struct Avx512Mask {
  static uint32_t le(__m256 a, __m256 b) { return uint32_t(_mm256_cmp_ps_mask(a, b, _CMP_LE_OQ)); }
};

}  // namespace

void trace_avx512_8(const WideView<8>& v, const Ray* rays, size_t n, Query q, Hit* hits, RayCounters* c) {
  if (v.qnodes) wide_trace_batch<8, QuantBox<Lanes8<Avx512Mask>, 8, Pack4Leaf, QBytes8>>(v, rays, n, q, hits, c);
  else wide_trace_batch<8, LaneBox<Lanes8<Avx512Mask>, 8, Pack4Leaf>>(v, rays, n, q, hits, c);
}

}  // namespace bvhlab::simd

#undef BVHLAB_SIMD_TARGET_REGION
#pragma GCC pop_options
