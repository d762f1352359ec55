// The exact SAH object split of a small node (binned_sah, sbvh): every boundary of the
// centroid order on every axis, the full sweep of sweep_sah (Wald, Boulos & Shirley
// 2007) at a size where it costs less than clearing and sweeping bins, and never worse
// than a binned split. One copy, so both builders split small nodes alike.
#pragma once

#include <cstdint>
#include <limits>

#include "builders/detail/binning.hpp"
#include "builders/detail/sah_split.hpp"

namespace bvhlab::detail {

// Nodes of at most this many primitives are split exactly. Measured in binned_sah on
// cgal:refined_elephant@subdiv=2 (one thread, time per node): 1.5x faster than 16 bins
// for n < 8, even at 8..15, slower above (an insertion sort per axis).
inline constexpr uint32_t kExactMax = 12;

struct ExactSplit {
  double cost = std::numeric_limits<double>::infinity();
  int axis = 0;
  uint32_t k = 0;                   // the left side: order[axis][0 .. k)
  uint8_t order[3][kExactMax];      // per axis, by (centroid, id)
  Box4 box[kExactMax];              // of p[i]
};

// The cheapest split of p[0 .. n), 2 <= n <= kExactMax, by the cost of sah_split.hpp.
inline void find_exact_split(const PrimRef* p, uint32_t n, double area, const CommonConfig& common, ExactSplit& s) {
  float c[3][kExactMax];
  for (uint32_t i = 0; i < n; ++i) {
    float cc[4];
    L4::storeu(cc, centroid4(p[i]));
    for (int a = 0; a < 3; ++a) c[a][i] = cc[a];
    s.box[i] = Box4::of(p[i]);
  }
  for (int a = 0; a < 3; ++a) {
    uint8_t* o = s.order[a];
    for (uint32_t i = 0; i < n; ++i) {  // insertion sort by (centroid, id)
      uint32_t j = i;
      for (; j > 0 && (c[a][o[j - 1]] > c[a][i] || (c[a][o[j - 1]] == c[a][i] && p[o[j - 1]].id > p[i].id)); --j)
        o[j] = o[j - 1];
      o[j] = static_cast<uint8_t>(i);
    }
  }
  s.cost = std::numeric_limits<double>::infinity();
  s.axis = 0;
  s.k = 0;
  double right_area[kExactMax];
  for (int a = 0; a < 3; ++a) {
    const uint8_t* o = s.order[a];
    Box4 b = Box4::empty();
    for (uint32_t k = n - 1; k >= 1; --k) {
      b.extend(s.box[o[k]]);
      right_area[k] = area_of(b);
    }
    b = Box4::empty();
    for (uint32_t k = 1; k < n; ++k) {
      b.extend(s.box[o[k - 1]]);
      const double cost = sah_split_cost(common, area, area_of(b), k, right_area[k], n - k);
      if (cost < s.cost) {
        s.cost = cost;
        s.axis = a;
        s.k = k;
      }
    }
  }
}

// Writes p[0 .. n) in the split's order (left side first) through `tmp`, with the
// boxes and centroid boxes of both sides.
inline void apply_exact_split(PrimRef* p, uint32_t n, const ExactSplit& s, PrimRef* tmp, Box4& lb, Box4& rb,
                              Box4& lc, Box4& rc) {
  lb = rb = lc = rc = Box4::empty();
  for (uint32_t k = 0; k < n; ++k) {
    const uint32_t i = s.order[s.axis][k];
    tmp[k] = p[i];
    const F4 cc = centroid4(p[i]);
    if (k < s.k) {
      lb.extend(s.box[i]);
      lc.extend(cc, cc);
    } else {
      rb.extend(s.box[i]);
      rc.extend(cc, cc);
    }
  }
  for (uint32_t k = 0; k < n; ++k) p[k] = tmp[k];
}

}  // namespace bvhlab::detail
