// The scalar wide kernel: the reference every SIMD kernel is tested against. One child
// box at a time, with intersect_box's arithmetic on the node's structure of arrays.
#include "traversal/intersect.hpp"
#include "traversal/traverse_wide.hpp"

#include "traversal/detail/wide_loop.hpp"

namespace bvhlab::simd {
namespace {

struct ScalarBox {
  struct RayState {
    const RayPrecomp& r;
    explicit RayState(const RayPrecomp& rp) : r(rp) {}
  };
  template <int W>
  uint32_t test(const WideNode<W>& n, const RayState& rs, float cull, float* tnear) const {
    const RayPrecomp& r = rs.r;
    uint32_t mask = 0;
    for (int s = 0; s < W; ++s) {
      float tn = r.tmin, box_far = __builtin_inff();
      for (int a = 0; a < 3; ++a) {
        const float* near_row = r.near_off[a] == 0 ? n.lo[a] : n.hi[a];
        const float* far_row = r.near_off[a] == 0 ? n.hi[a] : n.lo[a];
        const float nd = (near_row[s] - r.org[a]) * r.inv_dir[a];
        const float fd = (far_row[s] - r.org[a]) * r.inv_dir[a];
        tn = nd > tn ? nd : tn;
        box_far = fd < box_far ? fd : box_far;
      }
      box_far *= kBoxFarScale;
      const float tf = box_far < cull ? box_far : cull;
      tnear[s] = tn;
      mask |= uint32_t(tn <= tf) << s;
    }
    return mask;
  }
};

}  // namespace

void trace_scalar4(const WideView<4>& v, const Ray* rays, size_t n, Query q, Hit* hits, RayCounters* c) {
  wide_trace_batch<4, ScalarBox>(v, rays, n, q, hits, c);
}
void trace_scalar8(const WideView<8>& v, const Ray* rays, size_t n, Query q, Hit* hits, RayCounters* c) {
  wide_trace_batch<8, ScalarBox>(v, rays, n, q, hits, c);
}

}  // namespace bvhlab::simd
