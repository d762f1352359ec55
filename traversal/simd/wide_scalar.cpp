// The scalar wide kernel: the reference every SIMD kernel is tested against, one child
// box and one triangle at a time (the lane policy is core's Lanes1, a single float).
#include "core/simd.hpp"
#include "traversal/intersect.hpp"
#include "traversal/traverse_wide.hpp"

#include "traversal/detail/wide_lanes.hpp"
#include "traversal/detail/wide_loop.hpp"

namespace bvhlab::simd {

void trace_scalar4(const WideView<4>& v, const Ray* rays, size_t n, Query q, Hit* hits, RayCounters* c) {
  if (v.qnodes) wide_trace_batch<4, QuantBox<Lanes1, 4, ScalarLeaf, QBytes1>>(v, rays, n, q, hits, c);
  else wide_trace_batch<4, LaneBox<Lanes1, 4, ScalarLeaf>>(v, rays, n, q, hits, c);
}
void trace_scalar8(const WideView<8>& v, const Ray* rays, size_t n, Query q, Hit* hits, RayCounters* c) {
  if (v.qnodes) wide_trace_batch<8, QuantBox<Lanes1, 8, ScalarLeaf, QBytes1>>(v, rays, n, q, hits, c);
  else wide_trace_batch<8, LaneBox<Lanes1, 8, ScalarLeaf>>(v, rays, n, q, hits, c);
}

}  // namespace bvhlab::simd
