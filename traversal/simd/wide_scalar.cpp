// The scalar wide kernel: the reference every SIMD kernel is tested against, one child
// box and one triangle at a time (the lane policy is a single float).
#include "traversal/intersect.hpp"
#include "traversal/traverse_wide.hpp"

#include "traversal/detail/wide_lanes.hpp"
#include "traversal/detail/wide_loop.hpp"

namespace bvhlab::simd {
namespace {

struct OneLane {
  using V = float;
  static constexpr int N = 1;
  static V set1(float x) { return x; }
  static V load(const float* p) { return *p; }
  static V sub(V a, V b) { return a - b; }
  static V mul(V a, V b) { return a * b; }
  static V max(V a, V b) { return a > b ? a : b; }
  static V min(V a, V b) { return a < b ? a : b; }
  static void store(float* p, V a) { *p = a; }
  static uint32_t le_mask(V a, V b) { return a <= b ? 1u : 0u; }
  static constexpr bool kPacks = false;  // the reference tests triangle by triangle
  template <bool AnyHit>
  static bool leaf(const TrianglePack4&, uint32_t, const RayPrecomp&, Hit&) { return false; }
};

}  // namespace

void trace_scalar4(const WideView<4>& v, const Ray* rays, size_t n, Query q, Hit* hits, RayCounters* c) {
  wide_trace_batch<4, LaneBox<OneLane, 4>>(v, rays, n, q, hits, c);
}
void trace_scalar8(const WideView<8>& v, const Ray* rays, size_t n, Query q, Hit* hits, RayCounters* c) {
  wide_trace_batch<8, LaneBox<OneLane, 8>>(v, rays, n, q, hits, c);
}

}  // namespace bvhlab::simd
