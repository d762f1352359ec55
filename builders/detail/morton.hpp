// Morton (Z-order) codes of triangle centroids, the ordering behind LBVH
// (Lauterbach et al. 2009, "Fast BVH construction on GPUs"; Karras 2012, HPG).
// Centroids are quantized on a 2^k grid spanning the centroid box, and the k bits of
// each axis are interleaved x-y-z from the top, so that sorting by code sorts by
// position along a space-filling curve and a shared code prefix means a shared cell.
#pragma once

#include <cstdint>
#include <vector>

#include "core/geometry.hpp"

namespace bvhlab::detail {

// 30-bit codes (10 bits per axis) or 63-bit codes (21 bits per axis).
enum class MortonBits : uint32_t { k30 = 30, k63 = 63 };

// The quantization grid: 2^k cells per axis over the centroid box. An axis on which
// every centroid has the same value (a flat or empty box) maps to cell 0 instead of
// dividing by zero, so flat scenes still sort along the other two axes.
struct MortonGrid {
  Vec3 origin;
  double scale[3] = {0.0, 0.0, 0.0};  // cells per unit length; 0 on a degenerate axis
  uint32_t bits_per_axis = 10;

  MortonGrid(const Aabb& centroid_box, MortonBits bits);
  uint64_t code(Vec3 c) const;
};

// Spreads the low 21 bits of v so that bit i lands at bit 3i.
inline uint64_t spread_bits_21(uint64_t v) {
  v &= 0x1fffffull;
  v = (v | (v << 32)) & 0x001f00000000ffffull;
  v = (v | (v << 16)) & 0x001f0000ff0000ffull;
  v = (v | (v << 8)) & 0x100f00f00f00f00full;
  v = (v | (v << 4)) & 0x10c30c30c30c30c3ull;
  v = (v | (v << 2)) & 0x1249249249249249ull;
  return v;
}

// Spreads the low 10 bits of v so that bit i lands at bit 3i: the 21-bit spread of a
// 10-bit value ends at bit 27, so it fits 32 bits.
inline uint32_t spread_bits_10(uint32_t v) { return static_cast<uint32_t>(spread_bits_21(v & 0x3ffu)); }

// Box of all centroids, computed in parallel (min/max are exact, so the result does
// not depend on how the work is split).
Aabb centroid_bounds(const std::vector<Vec3>& centroids);

// codes[i] = Morton code of centroids[i], in parallel; `codes` holds centroids.size().
void morton_codes(const std::vector<Vec3>& centroids, const MortonGrid& grid, uint64_t* codes);

}  // namespace bvhlab::detail
