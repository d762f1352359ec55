// Embree 3's rtcBuildBVH as bvhlab builders: embree_low, embree_medium, embree_high
// (method, limits and when to use them: builders/embree.cpp).
#pragma once

#include "builders/builder.hpp"
#include "core/embree_limits.hpp"
#include "core/wide_tree.hpp"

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

// Embree's own W-wide tree (rtcBuildBVH with a branching factor of W, 4 or 8) as a wide
// layout (core/wide_tree.hpp, pack 4): the `embree4` / `embree8` layouts. Not derived
// from a binary tree, and, like every Embree build, not held to bvhlab's rule of the
// same bytes at any thread count.
template <int W>
WideTree<W> build_embree_wide(const BuildInput& in, const EmbreeConfig& cfg, Executor& exec, StageTime* time = nullptr);

}  // namespace bvhlab
