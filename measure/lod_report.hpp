// `scene.lod` of the result JSON (docs/results-schema.md) for `@lod=R` scenes: how far the
// decimated mesh is from the full one, geometrically (symmetric Hausdorff distance,
// metrics/hausdorff.hpp) and in the image (primary hits). docs/lod-and-advise.md.
#pragma once

#include <optional>

#include "core/executor.hpp"
#include "core/scene.hpp"
#include "measure/report.hpp"

namespace bvhlab {

// Primary rays of the default camera (traversal/rays.hpp) on the FULL mesh's bounds,
// traced through both meshes (Embree, closest hit). A ray differs when one mesh hits
// and the other misses, or when both hit and the distances differ by more than
// tolerance_rel * the full mesh's bounds diagonal (directions are unit, so t is a
// distance).
struct ImageDiff {
  uint64_t rays = 0;
  uint64_t hit_miss = 0;   // hit in one, miss in the other
  uint64_t distance = 0;   // both hit, |t_full - t_lod| > tolerance
  double tolerance_rel = 0.01;
  double fraction = 0.0;   // (hit_miss + distance) / rays
};
ImageDiff image_diff(const Scene& full, const Scene& lod, uint32_t width, double tolerance_rel, Executor& exec);

inline constexpr uint32_t kLodImageWidth = 256;      // 65,536 rays, as the default primary set
inline constexpr double kLodImageToleranceRel = 0.01;

// The `scene.lod` object, or nullopt when `scene.name` has no @lod modifier. Loads
// the full mesh (the argument without @lod), measures, and remembers the answer for
// the last scene asked (name + hash), so a sweep of builders over one level pays once.
std::optional<Json> lod_json(const Scene& scene, Executor& exec);

}  // namespace bvhlab
