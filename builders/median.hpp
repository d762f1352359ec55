// Median split (builders/median.cpp): the simplest top-down BVH, a baseline.
#pragma once

#include "builders/builder.hpp"

namespace bvhlab {

enum class MedianMode { kObject, kSpatial };

struct MedianConfig {
  // object: the median triangle on the longest centroid axis; spatial: the middle of the
  // centroid box (the object median where one side would be empty).
  MedianMode mode = MedianMode::kObject;
  CommonConfig common;
};

Tree build_median(const BuildInput& in, const MedianConfig& cfg, Executor& exec);

}  // namespace bvhlab
