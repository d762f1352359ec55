// Spatial split BVH (builders/sbvh.cpp; Stich, Friedrich & Dietrich 2009, "Spatial
// splits in bounding volume hierarchies", HPG): binned SAH with spatial splits, for
// scenes of large or long, diagonal triangles.
#pragma once

#include "builders/builder.hpp"

namespace bvhlab {

inline constexpr uint32_t kMaxSbvhBins = 256;
// References in all, at most: node indices (up to 2 refs - 1) must fit a u32.
inline constexpr uint64_t kMaxSbvhRefs = (uint64_t(1) << 31) - 1;

struct SbvhConfig {
  uint32_t bins = 32;          // object (centroid) bins of big nodes, as binned_sah
  uint32_t spatial_bins = 32;  // spatial bins per axis of big nodes (16 lost 5% SAH on conference)
  float alpha = 1e-4f;         // spatial splits only where the object children overlap > alpha * SA(root)
  float budget = 2.f;          // at most budget * triangles references in all
  CommonConfig common;
};

// The reference array's length for `triangles` and `budget`: floor(budget * triangles),
// at least `triangles`. InputError, naming both, above kMaxSbvhRefs.
uint32_t sbvh_reference_capacity(uint32_t triangles, float budget);

// `in.scene` must be set (the triangles are clipped). Throws InputError when the
// budget over the input's size exceeds kMaxSbvhRefs.
Tree build_sbvh(const BuildInput& in, const SbvhConfig& cfg, Executor& exec);

}  // namespace bvhlab
