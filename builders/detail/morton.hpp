// Morton (Z-order) codes of triangle centroids, the ordering behind LBVH
// (Lauterbach et al. 2009, "Fast BVH construction on GPUs"; Karras 2012, HPG).
// Centroids are quantized on a 2^k grid spanning the centroid box, and the k bits of
// each axis are interleaved x-y-z from the top, so that sorting by code sorts by
// position along a space-filling curve and a shared code prefix means a shared cell.
#pragma once

#include <cstdint>
#include <vector>

#include "builders/detail/huge_pages.hpp"
#include "builders/detail/radix_sort.hpp"
#include "core/geometry.hpp"
#include "core/parallel.hpp"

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

// Primitives in Morton order, for lbvh and ploc: order[k] is the input index of the
// k-th primitive in code order (equal codes by input index) and codes[k] its code;
// both hold centroids.size(). gather(k) is called once per k, in parallel, as soon as
// order[k] is known, so the caller gathers its per-primitive data (boxes) into sorted
// order in the same pass instead of another one over memory.
template <class Gather>
void sort_by_morton(const std::vector<Vec3>& centroids, const MortonGrid& grid, MortonBits bits, uint32_t* order,
                    uint64_t* codes, Gather&& gather) {
  const uint32_t n = static_cast<uint32_t>(centroids.size());
  if (bits == MortonBits::k30) {
    // Code and index fit one word: sort 8-byte keys only, on the code bits.
    par::for_range<uint32_t>(0, n, par::kGrainElements, [&](const par::Range<uint32_t>& r) {
      for (uint32_t i = r.begin(); i != r.end(); ++i) codes[i] = (grid.code(centroids[i]) << 32) | i;
    });
    HugeBuffer<uint64_t> scratch = huge_buffer<uint64_t>(n);
    const uint64_t* sorted = radix_sort(codes, scratch.get(), n, 32, 62);
    par::for_range<uint32_t>(0, n, par::kGrainElements, [&](const par::Range<uint32_t>& r) {
      for (uint32_t k = r.begin(); k != r.end(); ++k) {
        const uint64_t c = sorted[k];
        order[k] = uint32_t(c);
        codes[k] = c >> 32;
        gather(k);
      }
    });
  } else {
    morton_codes(centroids, grid, codes);
    par::for_range<uint32_t>(0, n, par::kGrainElements, [&](const par::Range<uint32_t>& r) {
      for (uint32_t i = r.begin(); i != r.end(); ++i) order[i] = i;
    });
    radix_sort(codes, order, n, 0, 63);
    par::for_range<uint32_t>(0, n, par::kGrainElements, [&](const par::Range<uint32_t>& r) {
      for (uint32_t k = r.begin(); k != r.end(); ++k) gather(k);
    });
  }
}

}  // namespace bvhlab::detail
