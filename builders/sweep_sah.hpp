// Full-sweep SAH (builders/sweep_sah.cpp): every split position on three presorted
// centroid lists; the lowest SAH of bvhlab's builders without spatial splits.
#pragma once

#include "builders/builder.hpp"

namespace bvhlab {

struct SweepSahConfig {
  CommonConfig common;
};

Tree build_sweep_sah(const BuildInput& in, const SweepSahConfig& cfg, Executor& exec);

}  // namespace bvhlab
