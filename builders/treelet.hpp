// Treelet restructuring (builders/treelet.cpp; Karras & Aila 2013): a pass that rebuilds
// small treelets to their SAH-optimal topology, bottom-up; it never raises the SAH.
#pragma once

#include "builders/builder.hpp"

namespace bvhlab {

inline constexpr uint32_t kMaxTreeletSize = 10;

struct TreeletConfig {
  uint32_t size = 7;         // treelet leaves; the paper's choice: 7 balances quality and 3^n cost
  uint32_t iterations = 3;   // rounds over the tree; the paper saw little gain after 3
  bool fixed_gamma = false;  // schedule=fixed: gamma = size every round, as in the paper
};

// Rewrites `tree` (any builder's, spatial splits included) with `common`'s leaf sizes and
// SAH constants; keeps the input where the result's SAH would not be lower or equal.
void treelet_pass(Tree& tree, const CommonConfig& common, const TreeletConfig& cfg, Executor& exec);

}  // namespace bvhlab
