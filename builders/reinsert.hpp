// Insertion-based optimization (builders/reinsert.cpp; Bittner, Hapala & Havran 2013, in
// the batched parallel form of Meister & Bittner 2018): a pass that moves subtrees of the
// worst inner nodes to where they raise the SAH least; it never raises the SAH.
#pragma once

#include "builders/builder.hpp"

namespace bvhlab {

struct ReinsertConfig {
  float batch = 0.1f;        // fraction of the inner nodes whose children move per round (docs/builders.md)
  uint32_t iterations = 16;  // rounds at most; a round that moves nothing ends the pass
};

// Rewrites `tree` (any builder's, spatial splits included: leaves move whole, references
// are kept) with `common`'s leaf sizes and SAH constants; keeps the input where the
// result's SAH would not be lower or equal.
void reinsert_pass(Tree& tree, const CommonConfig& common, const ReinsertConfig& cfg, Executor& exec);

}  // namespace bvhlab
