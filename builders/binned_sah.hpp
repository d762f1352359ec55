// Binned SAH (builders/binned_sah.cpp, Wald 2007): the default builder.
#pragma once

#include "builders/builder.hpp"

namespace bvhlab {

inline constexpr uint32_t kMaxBinnedSahBins = 256;

struct BinnedSahConfig {
  uint32_t bins = 32;  // bins of a big node; 8-32 is the useful range (Wald 2007), Embree uses 32
  CommonConfig common;
};

Tree build_binned_sah(const BuildInput& in, const BinnedSahConfig& cfg, Executor& exec);

}  // namespace bvhlab
