// Embree 3's rtcBuildBVH as bvhlab builders: embree_low, embree_medium, embree_high
// (method, limits and when to use them: builders/embree.cpp).
#pragma once

#include "builders/builder.hpp"
#include "core/embree_limits.hpp"

namespace bvhlab {

// Embree's leaves hold at most this many primitives (RTC_BUILD_MAX_PRIMITIVES_PER_LEAF).
inline constexpr uint32_t kEmbreeMaxLeafSize = 32;

struct EmbreeConfig {
  EmbreeQuality quality = EmbreeQuality::Medium;  // embree_low, embree_medium, embree_high
  CommonConfig common;                            // max_leaf_size at most kEmbreeMaxLeafSize
};

// Builds with rtcBuildBVH and converts Embree's tree into bvhlab's. Reports the parts
// "prepare", "embree_call" (kEmbreeCallPart) and "convert" to `time` when given. With
// `serial_oracle`, Embree's tree is also converted by the plain serial depth-first
// walk, which the parallel conversion must match byte for byte (tests). HIGH needs
// in.scene (it clips the triangles themselves).
Tree build_embree(const BuildInput& in, const EmbreeConfig& cfg, Executor& exec, StageTime* time = nullptr,
                  Tree* serial_oracle = nullptr);

}  // namespace bvhlab
