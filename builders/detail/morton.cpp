#include "builders/detail/morton.hpp"
#include "core/parallel.hpp"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_reduce.h>

#include <algorithm>
#include <cmath>

namespace bvhlab::detail {

MortonGrid::MortonGrid(const Aabb& box, MortonBits bits)
    : origin(box.min), bits_per_axis(bits == MortonBits::k30 ? 10 : 21) {
  const double cells = double(uint64_t(1) << bits_per_axis);
  for (int a = 0; a < 3; ++a) {
    const double extent = double(box.max[a]) - double(box.min[a]);
    // extent > 0 but tiny can still overflow cells / extent to inf; then the axis
    // carries no usable order either.
    const double s = extent > 0.0 ? cells / extent : 0.0;
    scale[a] = std::isfinite(s) ? s : 0.0;
  }
}

uint64_t MortonGrid::code(Vec3 c) const {
  const double max_cell = double((uint64_t(1) << bits_per_axis) - 1);
  uint64_t q[3];
  for (int a = 0; a < 3; ++a) {
    // The top edge of the box lands exactly on `cells`; clamp it into the last cell.
    const double x = (double(c[a]) - double(origin[a])) * scale[a];
    q[a] = uint64_t(std::clamp(x, 0.0, max_cell));
  }
  if (bits_per_axis == 10)
    return (uint64_t(spread_bits_10(uint32_t(q[0]))) << 2) | (uint64_t(spread_bits_10(uint32_t(q[1]))) << 1) |
           uint64_t(spread_bits_10(uint32_t(q[2])));
  return (spread_bits_21(q[0]) << 2) | (spread_bits_21(q[1]) << 1) | spread_bits_21(q[2]);
}

Aabb centroid_bounds(const std::vector<Vec3>& centroids) {
  return par::reduce_chunks(
      centroids.size(), par::kGrainElements, Aabb::empty(),
      [&](size_t begin, size_t end) {
        Aabb b;
        for (size_t i = begin; i != end; ++i) b.extend(centroids[i]);
        return b;
      },
      [](Aabb a, const Aabb& b) { return merge(a, b); });
}

void morton_codes(const std::vector<Vec3>& centroids, const MortonGrid& grid, uint64_t* codes) {
  par::for_range<size_t>(0, centroids.size(), par::kGrainElements, [&](const par::Range<size_t>& r) {
    for (size_t i = r.begin(); i != r.end(); ++i) codes[i] = grid.code(centroids[i]);
  });
}

}  // namespace bvhlab::detail
