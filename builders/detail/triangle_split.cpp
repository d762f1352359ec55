#include "builders/detail/triangle_split.hpp"
#include "core/parallel.hpp"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_reduce.h>

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <functional>
#include <limits>
#include <vector>

#include "core/clip.hpp"
#include "core/error.hpp"

namespace bvhlab::detail {
namespace {

struct Fragment {
  // The fragment itself, cut by the clip that EPO and sbvh use (core/clip.hpp); a cut
  // that would overflow its vertex array is not made, and the fragment stays whole.
  ClipPolygon poly;
  float lo[3], hi[3];
  uint32_t splits;
};

int64_t grid_cell(const MortonGrid& g, int a, double x) {
  const double max_cell = double((uint64_t(1) << g.bits_per_axis) - 1);
  return int64_t(std::clamp((x - double(g.origin[a])) * g.scale[a], 0.0, max_cell));
}

struct Plane {
  int axis = -1;
  float pos = 0.f;
  int rank = -1;  // Morton bit index: 3 * level + (2 - axis), x highest within a level
};

// The most significant grid plane strictly inside (lo, hi), at a float position.
Plane grid_plane(const MortonGrid& g, const double lo[3], const double hi[3]) {
  Plane best;
  for (int a = 0; a < 3; ++a) {
    if (g.scale[a] == 0.0) continue;
    const int64_t ql = grid_cell(g, a, lo[a]), qh = grid_cell(g, a, hi[a]);
    if (ql == qh) continue;
    const int level = std::bit_width(uint64_t(ql ^ qh)) - 1;
    const int rank = 3 * level + (2 - a);
    if (rank <= best.rank) continue;
    const int64_t cell = (qh >> level) << level;  // the first cell past the plane
    const float pos = float(double(g.origin[a]) + double(cell) / g.scale[a]);
    if (!(double(pos) > lo[a] && double(pos) < hi[a])) continue;
    best = {a, pos, rank};
  }
  return best;
}

double box_area(const float lo[3], const float hi[3]) {
  return surface_area(double(hi[0]) - lo[0], double(hi[1]) - lo[1], double(hi[2]) - lo[2]);
}

// The fragments of one triangle with `splits` cuts, depth-first (left before right),
// passed to `emit(lo, hi)`. Returns how many were emitted (<= splits + 1: a cut that
// cannot separate anything is dropped with the splits below it).
template <class Emit>
uint32_t split_one(const Triangle& t, const Aabb& box, uint32_t splits, const MortonGrid& grid, Emit&& emit) {
  std::vector<Fragment> stack;
  Fragment root;
  root.poly = ClipPolygon::of(t);
  for (int a = 0; a < 3; ++a) {
    root.lo[a] = box.min[a];
    root.hi[a] = box.max[a];
  }
  root.splits = splits;
  stack.push_back(root);
  uint32_t emitted = 0;
  while (!stack.empty()) {
    Fragment f = stack.back();
    stack.pop_back();
    Fragment l, r;
    bool cut = false;
    if (f.splits > 0) {
      double plo[3], phi[3];
      polygon_bounds(f.poly, plo, phi);
      Plane pl = grid_plane(grid, plo, phi);
      if (pl.axis < 0) {  // inside one grid cell: the middle of the longest axis
        int a = 0;
        for (int c = 1; c < 3; ++c)
          if (phi[c] - plo[c] > phi[a] - plo[a]) a = c;
        const float mid = float(0.5 * (plo[a] + phi[a]));
        if (double(mid) > plo[a] && double(mid) < phi[a]) pl = {a, mid, 0};
      }
      if (pl.axis >= 0 && clip_polygon(f.poly, pl.axis, double(pl.pos), &l.poly, &r.poly) && l.poly.n >= 2 && r.poly.n >= 2) {
        for (Fragment* c : {&l, &r}) {
          double clo[3], chi[3];
          polygon_bounds(c->poly, clo, chi);
          for (int a = 0; a < 3; ++a) {
            c->lo[a] = std::max(round_down(clo[a]), f.lo[a]);
            c->hi[a] = std::min(round_up(chi[a]), f.hi[a]);
          }
        }
        l.hi[pl.axis] = std::min(l.hi[pl.axis], pl.pos);
        r.lo[pl.axis] = std::max(r.lo[pl.axis], pl.pos);
        const uint32_t rest = f.splits - 1;
        const double al = box_area(l.lo, l.hi), ar = box_area(r.lo, r.hi);
        const uint32_t sl =
            al + ar > 0.0 ? std::min(rest, uint32_t(std::lround(double(rest) * al / (al + ar)))) : rest / 2;
        l.splits = sl;
        r.splits = rest - sl;
        cut = true;
      }
    }
    if (!cut) {
      emit(f.lo, f.hi);
      ++emitted;
      continue;
    }
    stack.push_back(r);
    stack.push_back(l);
  }
  return emitted;
}

}  // namespace

MortonGrid split_grid(const BuildInput& in, MortonBits bits) {
  const Aabb box = par::reduce_chunks(
      in.bounds.size(), par::kGrainElements, Aabb::empty(),
      [&](size_t begin, size_t end) {
        Aabb b;
        for (size_t i = begin; i != end; ++i) b.extend(in.bounds[i]);
        return b;
      },
      [](Aabb a, const Aabb& b) { return merge(a, b); });
  return MortonGrid(box, bits);
}

SplitInput split_triangles(const Scene& scene, const BuildInput& in, double budget, const MortonGrid& grid) {
  const uint32_t n = in.size();
  SplitInput out;
  const uint64_t max_extra = uint64_t(std::floor(std::clamp(budget, 0.0, 1.0) * double(n)));
  std::vector<double> priority(n, 0.0);
  par::for_range<uint32_t>(0, n, par::kGrainHeavy, [&](const par::Range<uint32_t>& r) {
    for (uint32_t k = r.begin(); k != r.end(); ++k) {
      const Triangle& t = scene.triangles[in.ids[k]];
      const Aabb& b = in.bounds[k];
      const double e1[3] = {double(t.v1.x) - t.v0.x, double(t.v1.y) - t.v0.y, double(t.v1.z) - t.v0.z};
      const double e2[3] = {double(t.v2.x) - t.v0.x, double(t.v2.y) - t.v0.y, double(t.v2.z) - t.v0.z};
      const double ideal = std::fabs(e1[1] * e2[2] - e1[2] * e2[1]) + std::fabs(e1[2] * e2[0] - e1[0] * e2[2]) +
                           std::fabs(e1[0] * e2[1] - e1[1] * e2[0]);
      const double excess = b.area() - ideal;
      const double lo[3] = {b.min.x, b.min.y, b.min.z}, hi[3] = {b.max.x, b.max.y, b.max.z};
      const Plane pl = grid_plane(grid, lo, hi);
      if (pl.axis < 0 || !(excess > 0.0) || !std::isfinite(excess)) continue;
      const double p = std::cbrt(std::ldexp(excess, pl.rank));
      if (std::isfinite(p)) priority[k] = p;
    }
  });

  // s_k = floor(scale * p_k) with the largest scale whose total stays within the
  // budget. The bounds come from a sequential sum and the totals are integers, so
  // every thread count finds the same scale.
  double sum = 0.0;
  uint64_t positive = 0;
  for (double p : priority) {
    sum += p;
    positive += p > 0.0;
  }
  std::vector<uint32_t> splits(n, 0);
  if (max_extra > 0 && sum > 0.0) {
    auto total = [&](double scale) {
      return par::reduce_chunks(
          n, uint32_t(par::kGrainElements), uint64_t(0),
          [&](uint32_t begin, uint32_t end) {
            uint64_t acc = 0;
            for (uint32_t k = begin; k != end; ++k)
              acc += uint64_t(std::min(std::floor(scale * priority[k]), double(max_extra)));
            return acc;
          },
          std::plus<uint64_t>());
    };
    double lo = double(max_extra) / sum;  // total(lo) <= max_extra, up to the rounding of sum
    if (total(lo) > max_extra) lo = 0.0;  // total(0) = 0
    double hi = double(max_extra + positive) / sum;
    for (int it = 0; it < 48 && hi > lo; ++it) {
      const double mid = 0.5 * (lo + hi);
      (total(mid) <= max_extra ? lo : hi) = mid;
    }
    par::for_range<uint32_t>(0, n, par::kGrainElements, [&](const par::Range<uint32_t>& r) {
      for (uint32_t k = r.begin(); k != r.end(); ++k)
        splits[k] = uint32_t(std::min(std::floor(lo * priority[k]), double(max_extra)));
    });
  }

  // Each reference gets splits + 1 slots; fragments are written there, then packed.
  std::vector<uint64_t> slot(size_t(n) + 1, 0);
  for (uint32_t k = 0; k < n; ++k) slot[k + 1] = slot[k] + splits[k] + 1;
  const uint64_t slots = slot[n];
  BVHLAB_CHECK(slots <= uint64_t(std::numeric_limits<uint32_t>::max()));
  std::vector<Aabb> boxes(slots);
  std::vector<uint32_t> made(n, 0);
  par::for_range<uint32_t>(0, n, par::kGrainHeavy, [&](const par::Range<uint32_t>& r) {
    for (uint32_t k = r.begin(); k != r.end(); ++k) {
      if (splits[k] == 0) {
        boxes[slot[k]] = in.bounds[k];
        made[k] = 1;
        continue;
      }
      uint64_t w = slot[k];
      made[k] = split_one(scene.triangles[in.ids[k]], in.bounds[k], splits[k], grid,
                          [&](const float lo[3], const float hi[3]) {
                            boxes[w++] = Aabb{Vec3(lo[0], lo[1], lo[2]), Vec3(hi[0], hi[1], hi[2])};
                          });
    }
  });

  std::vector<uint64_t> at(size_t(n) + 1, 0);
  for (uint32_t k = 0; k < n; ++k) at[k + 1] = at[k] + made[k];
  BuildInput& o = out.input;
  o.triangle_count = in.triangle_count;
  o.scene = in.scene;  // builders that clip (sbvh) cut the same triangles
  o.bounds.resize(at[n]);
  o.centroids.resize(at[n]);
  o.ids.resize(at[n]);
  par::for_range<uint32_t>(0, n, par::kGrainHeavy, [&](const par::Range<uint32_t>& r) {
    for (uint32_t k = r.begin(); k != r.end(); ++k)
      for (uint32_t j = 0; j < made[k]; ++j) {
        const Aabb& b = boxes[slot[k] + j];
        o.bounds[at[k] + j] = b;
        o.centroids[at[k] + j] = b.center();
        o.ids[at[k] + j] = in.ids[k];
      }
  });
  out.fragments = uint32_t(at[n] - n);
  return out;
}

}  // namespace bvhlab::detail
