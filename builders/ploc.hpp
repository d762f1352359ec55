// PLOC (builders/ploc.cpp; Meister & Bittner 2018): bottom-up clustering of Morton-sorted
// primitives by nearest neighbour within a window, then an SAH leaf collapse.
#pragma once

#include <cstdint>

#include "builders/builder.hpp"
#include "builders/detail/morton.hpp"

namespace bvhlab {

inline constexpr uint32_t kMaxPlocRadius = 256;

struct PlocConfig {
  // Neighbours searched on each side of a cluster in the Morton-ordered cluster array.
  // The search costs O(radius) per cluster and iteration; the gain flattens past 16-32
  // (measured table in docs/builders.md; the paper reached the same conclusion).
  uint32_t radius = 16;
  // As LbvhConfig::bits: the order only seeds the windows, so 30 bits suffice unless
  // the scene's detail spans more than ~1000x in scale.
  detail::MortonBits bits = detail::MortonBits::k30;
  bool collapse_sah = true;  // collapse=none keeps leaves of min_leaf_size triangles
  // search=exact: a scalar search in double with the pair order spelled out, the
  // reference the 4-lane search is measured against (tests, SAH studies); many times slower.
  bool exact_search = false;
  CommonConfig common;
};

Tree build_ploc(const BuildInput& in, const PlocConfig& cfg, Executor& exec);

}  // namespace bvhlab
