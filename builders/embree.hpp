// Embree 3's rtcBuildBVH as bvhlab builders: embree_low, embree_medium, embree_high
// (method, limits and when to use them: builders/embree.cpp).
#pragma once

#include "builders/builder.hpp"
#include "core/embree_limits.hpp"

namespace bvhlab {

// Embree's leaves hold at most this many primitives (RTC_BUILD_MAX_PRIMITIVES_PER_LEAF).
inline constexpr uint32_t kEmbreeMaxLeafSize = 32;

// Builds with rtcBuildBVH at `quality` and converts Embree's tree into `tree`.
// Reports the parts "prepare", "embree_call" (kEmbreeCallPart) and "convert" to
// ctx.time. With `serial_oracle`, Embree's tree is also converted by the plain serial
// depth-first walk, which the parallel conversion must match byte for byte (tests).
void build_embree(Tree& tree, const BuildContext& ctx, EmbreeQuality quality, Tree* serial_oracle = nullptr);

}  // namespace bvhlab
