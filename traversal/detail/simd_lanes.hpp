// The SIMD lane policy of wide_lanes.hpp for 128-bit (SSE) and 256-bit (AVX2, AVX-512)
// registers: the register width picks the instructions, Mask::le how a comparison
// becomes a bit mask (movemask, or AVX-512's mask registers). Leaves are tested four triangles at a time
// (tri4_sse.hpp). Included after the kernel's target pragma; a kernel instantiates only
// its own register width, so the SSE file emits no AVX instruction. No include guard.
#include <immintrin.h>

namespace {

// The register of a width, by specialisation: a vector type given as a template
// argument loses its attributes (GCC's -Wignored-attributes), a member typedef keeps them.
template <int kBits>
struct Register;
template <>
struct Register<128> {
  using type = __m128;
};
template <>
struct Register<256> {
  using type = __m256;
};

template <int kBits, class Mask>
struct SimdLanes {
  using V = typename Register<kBits>::type;
  static constexpr bool kWide = kBits == 256;
  static constexpr int N = kWide ? 8 : 4;
  static V set1(float x) {
    if constexpr (kWide) return _mm256_set1_ps(x); else return _mm_set1_ps(x);
  }
  static V load(const float* p) {
    if constexpr (kWide) return _mm256_load_ps(p); else return _mm_load_ps(p);
  }
  static V sub(V a, V b) {
    if constexpr (kWide) return _mm256_sub_ps(a, b); else return _mm_sub_ps(a, b);
  }
  static V mul(V a, V b) {
    if constexpr (kWide) return _mm256_mul_ps(a, b); else return _mm_mul_ps(a, b);
  }
  static V max(V a, V b) {  // a > b ? a : b
    if constexpr (kWide) return _mm256_max_ps(a, b); else return _mm_max_ps(a, b);
  }
  static V min(V a, V b) {  // a < b ? a : b
    if constexpr (kWide) return _mm256_min_ps(a, b); else return _mm_min_ps(a, b);
  }
  static void store(float* p, V a) {
    if constexpr (kWide) _mm256_store_ps(p, a); else _mm_store_ps(p, a);
  }
  static uint32_t le_mask(V a, V b) { return Mask::le(a, b); }
  static constexpr bool kPacks = true;
  template <bool AnyHit>
  static bool leaf(const bvhlab::TrianglePack4& p, uint32_t n, const bvhlab::RayPrecomp& r, bvhlab::Hit& best) {
    return test_pack4<AnyHit>(p, n, r, best);
  }
};

}  // namespace
