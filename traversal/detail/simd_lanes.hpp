// The 8-lane policy of core/simd.hpp's vocabulary for the AVX2 and AVX-512 kernels: a
// 256-bit register of floats, with core's Lanes4 names and meanings (splat, load,
// store, min, max, le_mask; + - * are __m256's own operators). It lives here, not in
// core/simd.hpp, because its instructions exist only inside a kernel's
// `#pragma GCC target` and its functions have to be that kernel's own copies (this
// anonymous namespace): a shared copy with external linkage could be the AVX-512
// kernel's, handed by the linker to a CPU with AVX2 alone; and 256-bit vectors passed
// by value outside such a region change the ABI. Mask::le is how a comparison becomes
// a bit mask (movemask, or AVX-512's mask registers).
// Included after the kernel's target pragma; no include guard.
#include <immintrin.h>

namespace {

template <class Mask>
struct Lanes8 {
  using V = __m256;
  static constexpr int N = 8;
  static V splat(float x) { return _mm256_set1_ps(x); }
  static V load(const float* p) { return _mm256_load_ps(p); }
  static void store(float* p, V a) { _mm256_store_ps(p, a); }
  static V min(V a, V b) { return _mm256_min_ps(a, b); }  // a < b ? a : b
  static V max(V a, V b) { return _mm256_max_ps(a, b); }  // a > b ? a : b
  static uint32_t le_mask(V a, V b) { return Mask::le(a, b); }
};

// Quantized planes eight at a time (vpmovzxbd, vcvtdq2ps, vfmadd: q * cell is exact,
// so the fused sum has the bits of the separate one), and the used slots of an 8-wide
// node from its meta bytes in one compare (QuantBox of wide_lanes.hpp).
struct QBytes8 {
  static __m256 plane(const uint8_t* p, __m256 origin, __m256 cell) {
    const __m256 q = _mm256_cvtepi32_ps(_mm256_cvtepu8_epi32(_mm_loadl_epi64(reinterpret_cast<const __m128i*>(p))));
    return _mm256_fmadd_ps(q, cell, origin);
  }
  template <int W>
  static uint32_t used(const uint8_t* meta) {
    static_assert(W == 8);
    const __m128i empty =
        _mm_cmpeq_epi8(_mm_loadl_epi64(reinterpret_cast<const __m128i*>(meta)), _mm_set1_epi8(-1));
    return ~uint32_t(_mm_movemask_epi8(empty)) & 0xffu;
  }
};

}  // namespace
