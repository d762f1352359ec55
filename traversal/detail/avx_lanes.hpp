// The eight-lane policy of wide_lanes.hpp on 256-bit registers, shared by the AVX2 and
// AVX-512 kernels, which differ only in how a comparison becomes a bit mask (Mask::le).
// Included after the kernel's target pragma; no include guard.
#include <immintrin.h>

namespace {

template <class Mask>
struct AvxLanes {
  using V = __m256;
  static constexpr int N = 8;
  static V set1(float x) { return _mm256_set1_ps(x); }
  static V load(const float* p) { return _mm256_load_ps(p); }
  static V sub(V a, V b) { return _mm256_sub_ps(a, b); }
  static V mul(V a, V b) { return _mm256_mul_ps(a, b); }
  static V max(V a, V b) { return _mm256_max_ps(a, b); }  // a > b ? a : b
  static V min(V a, V b) { return _mm256_min_ps(a, b); }  // a < b ? a : b
  static void store(float* p, V a) { _mm256_store_ps(p, a); }
  static uint32_t le_mask(V a, V b) { return Mask::le(a, b); }
};

// The kernels' box test: boxes on eight lanes, triangles four at a time.
template <class Mask>
struct AvxBox : LaneBox<AvxLanes<Mask>, 8> {
  static constexpr bool kPacks = true;
  template <bool AnyHit>
  bool leaf(const bvhlab::TrianglePack4& p, uint32_t n, const bvhlab::RayPrecomp& r, bvhlab::Hit& best) const {
    return test_pack4<AnyHit>(p, n, r, best);
  }
};

}  // namespace
