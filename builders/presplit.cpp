// Pre-splitting as a stage any builder can take (the common key `presplit`, e.g.
// `binned_sah:presplit=0.3`): before the build, triangles whose boxes are much larger
// than themselves are cut into fragments, each a reference of its own with the
// fragment's box, and the builder sees those references instead of the triangles.
//
// Method: Karras & Aila 2013, "Fast parallel construction of high-quality bounding
// volume hierarchies" (HPG), section 5, as lbvh:split has it (builders/detail/
// triangle_split.hpp, cutting with core/clip.hpp): a budget of at most
// floor(budget * n) extra fragments shared by the priority (2^i (A_box - A_ideal))^(1/3),
// the cuts on the planes of the Morton grid over the scene's triangle box. That grid is
// the hierarchy's own only for lbvh; for a top-down SAH builder its planes are a
// spatial prior of the same kind as the early split clipping of Dammertz & Keller 2008:
// a cut halves a long triangle at a power-of-two plane of the scene box, where a
// top-down split of the scene is likely to lie. Deterministic: the fragments are a pure
// function of the input (integer budget shares, a fixed cut order).
#include <chrono>

#include "builders/builder.hpp"
#include "builders/detail/triangle_split.hpp"
#include "core/error.hpp"

namespace bvhlab {

Tree build_presplit(const BuildContext& ctx, float budget, const std::function<Tree(const BuildContext&)>& build) {
  BVHLAB_CHECK(ctx.input.scene != nullptr);  // the fragments are cut from the triangles themselves
  const auto t0 = std::chrono::steady_clock::now();
  const detail::MortonGrid grid = detail::split_grid(ctx.input, detail::MortonBits::k30);
  const detail::SplitInput split = detail::split_triangles(*ctx.input.scene, ctx.input, budget, grid);
  if (ctx.time)
    ctx.time->report_part("presplit",
                          std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
  const BuildContext inner{ctx.scene, split.input, ctx.common, ctx.exec, ctx.time};
  Tree tree = build(inner);
  if (split.fragments > 0) tree.spatial_splits = true;
  return tree;
}

}  // namespace bvhlab
