// Refit (builders/refit.cpp; Wald, Boulos, Shirley 2007): a pass that keeps the tree's
// topology and recomputes every box for another scene's vertices.
#pragma once

#include "builders/builder.hpp"

namespace bvhlab {

// `target` has the tree's scene's triangle count and excluded triangles.
void refit_pass(Tree& tree, const Scene& target, Executor& exec);

}  // namespace bvhlab
