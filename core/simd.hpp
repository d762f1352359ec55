// The SIMD lane vocabulary of bvhlab: the one set of lane types and operations that the
// binned builders' box math (builders/detail/binning.hpp), PLOC's neighbour search
// (builders/ploc.cpp) and the wide traversal kernels (traversal/detail/wide_lanes.hpp,
// traversal/detail/tri4_sse.hpp) are written in.
//
// A lane policy L is a struct of static functions over its register type:
//   V, N           the register of N float lanes
//   splat(x)       x in every lane
//   load(p)        N floats from p, aligned to the register; loadu(p): unaligned
//   store(p, a)    aligned; storeu(p, a): unaligned
//   min(a, b)      a < b ? a : b, lane by lane; max(a, b): a > b ? a : b. The first
//                  operand only where the comparison holds (as minps/maxps), so a NaN
//                  or an equal-valued zero of sign gives b, on every path
//   le_mask(a, b)  bit i set where a[i] <= b[i] (clear where either is NaN)
// and + - * / are the register's own operators (GCC vector extensions, or the scalar
// ones for N = 1): IEEE lane by lane, never fused, as the project compiles with
// -ffp-contract=off. Lanes4 adds int32 lanes (I), the comparisons eq, lt, gt, le, ge
// (an I of all-ones where true, zero where false, as the operators == < > <= >= give),
// sign_mask, select and the conversions the builders need.
//
// Lanes1 (one float) and Lanes4 (SSE2, the x86-64 baseline, so no dispatch; GCC vector
// extensions elsewhere) are here. The 8-lane policies of the AVX2 and AVX-512 kernels
// are in traversal/detail/simd_lanes.hpp: their instructions exist only inside those
// kernels' target pragmas, and each has to be a copy of the kernel's own (internal
// linkage), never a shared one the linker could hand to a CPU without the extension.
//
// Everything here is compiled for the baseline target: include this header before any
// `#pragma GCC target` (the kernels do), so its functions are the portable copies that
// every translation unit shares and that GCC inlines into the target-specific kernels.
#pragma once

#if defined(BVHLAB_SIMD_TARGET_REGION)
#error "core/simd.hpp is included inside a kernel's target pragma: include it before the pragma"
#endif

#include <cstdint>
#include <cstring>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace bvhlab::simd {

// Four float lanes and four int32 lanes, 16 bytes each, aligned to 16.
using F4 = float __attribute__((vector_size(16)));
using I4 = int32_t __attribute__((vector_size(16)));

// One lane: the scalar reference of every policy.
struct Lanes1 {
  using V = float;
  static constexpr int N = 1;
  static V splat(float x) { return x; }
  static V load(const float* p) { return *p; }
  static V loadu(const float* p) { return *p; }
  static void store(float* p, V a) { *p = a; }
  static void storeu(float* p, V a) { *p = a; }
  static V min(V a, V b) { return a < b ? a : b; }
  static V max(V a, V b) { return a > b ? a : b; }
  static uint32_t le_mask(V a, V b) { return a <= b ? 1u : 0u; }
};

// Four lanes of float (V = F4) and int32 (I = I4).
struct Lanes4 {
  using V = F4;
  using I = I4;
  static constexpr int N = 4;

#if defined(__SSE2__)
  static V splat(float x) { return _mm_set1_ps(x); }
  static V set(float x, float y, float z, float w) { return _mm_setr_ps(x, y, z, w); }
  static V load(const float* p) { return _mm_load_ps(p); }
  static V loadu(const float* p) { return _mm_loadu_ps(p); }
  static void store(float* p, V a) { _mm_store_ps(p, a); }
  static void storeu(float* p, V a) { _mm_storeu_ps(p, a); }
  static V min(V a, V b) { return _mm_min_ps(a, b); }
  static V max(V a, V b) { return _mm_max_ps(a, b); }
  static uint32_t le_mask(V a, V b) { return uint32_t(_mm_movemask_ps(_mm_cmple_ps(a, b))); }
  // Comparisons as all-ones or zero lanes, as a == b etc. give them; written as SSE's
  // compares so that a kernel of wider target (AVX-512) keeps them in vector registers.
  static I eq(V a, V b) { return I(_mm_castps_si128(_mm_cmpeq_ps(a, b))); }
  static I lt(V a, V b) { return I(_mm_castps_si128(_mm_cmplt_ps(a, b))); }
  static I gt(V a, V b) { return I(_mm_castps_si128(_mm_cmpgt_ps(a, b))); }
  static I le(V a, V b) { return I(_mm_castps_si128(_mm_cmple_ps(a, b))); }
  static I ge(V a, V b) { return I(_mm_castps_si128(_mm_cmpge_ps(a, b))); }
  // Bit i set where lane i of m is negative (all-ones masks: where it is true).
  static uint32_t sign_mask(I m) { return uint32_t(_mm_movemask_ps(_mm_castsi128_ps(__m128i(m)))); }
  // Toward zero; INT32_MIN where the value is NaN or out of int32's range (cvttps2dq).
  static I trunc(V a) { return I(_mm_cvttps_epi32(a)); }
  static I loadu(const int32_t* p) { return I(_mm_loadu_si128(reinterpret_cast<const __m128i*>(p))); }
  static void storeu(int32_t* p, I a) { _mm_storeu_si128(reinterpret_cast<__m128i*>(p), __m128i(a)); }
#else
  static V splat(float x) { return V{x, x, x, x}; }
  static V set(float x, float y, float z, float w) { return V{x, y, z, w}; }
  static V load(const float* p) { return loadu(p); }
  static V loadu(const float* p) {
    V v;
    std::memcpy(&v, p, sizeof v);
    return v;
  }
  static void store(float* p, V a) { storeu(p, a); }
  static void storeu(float* p, V a) { std::memcpy(p, &a, sizeof a); }
  static V min(V a, V b) { return a < b ? a : b; }
  static V max(V a, V b) { return a > b ? a : b; }
  static uint32_t le_mask(V a, V b) { return sign_mask(a <= b); }
  static I eq(V a, V b) { return a == b; }
  static I lt(V a, V b) { return a < b; }
  static I gt(V a, V b) { return a > b; }
  static I le(V a, V b) { return a <= b; }
  static I ge(V a, V b) { return a >= b; }
  static uint32_t sign_mask(I m) {
    uint32_t bits = 0;
    for (int i = 0; i < 4; ++i) bits |= uint32_t(m[i] < 0) << i;
    return bits;
  }
  static I trunc(V a) {
    I r;
    for (int i = 0; i < 4; ++i) r[i] = a[i] > -2147483904.f && a[i] < 2147483648.f ? int32_t(a[i]) : INT32_MIN;
    return r;
  }
  static I loadu(const int32_t* p) {
    I v;
    std::memcpy(&v, p, sizeof v);
    return v;
  }
  static void storeu(int32_t* p, I a) { std::memcpy(p, &a, sizeof a); }
#endif

  static I splat(int32_t x) { return I{x, x, x, x}; }
  static I min(I a, I b) { return a < b ? a : b; }
  // The same 128 bits read as the other lane type.
  static I bits(V a) { return I(a); }
  static V floats(I a) { return V(a); }
  // All-ones in lane `lane` (0..3), zero in the others.
  static I lane_mask(int lane) { return I{0, 1, 2, 3} == lane; }
  // a where m is all-ones, b where it is zero, bit for bit.
  static V select(I m, V a, V b) { return floats((m & bits(a)) | (~m & bits(b))); }
};

}  // namespace bvhlab::simd
