// Refit: new vertex positions, same topology.
//
// Method: every leaf box becomes the union of its triangles' boxes in the new scene,
// then every inner box the union of its two children, bottom-up (the standard update
// for deforming meshes; see Wald, Boulos, Shirley 2007, "Ray tracing deformable scenes
// using dynamic BVHs", TOG). Leaves are refit in one parallel_for; inner nodes level
// by level from the deepest, each level one parallel_for. Every box is a min/max of
// fixed inputs, so the result is the same bytes for any thread count.
//
// Spatial-split trees (references may repeat a triangle): the clipped piece each leaf
// held is not recorded, so leaf boxes are refit to the full triangle boxes; the tree
// stays valid but loses the tightening the splits had bought.
//
// When to choose it: for animation with coherent motion, where rebuilding every frame
// costs more than the rays lose to a tree that slowly degrades; rebuild (lbvh is the
// cheap choice) when the SAH has grown too far.
#include <tbb/parallel_for.h>

#include "builders/refit.hpp"
#include "core/parallel.hpp"
#include "core/error.hpp"
#include "core/tree_walk.hpp"

namespace bvhlab {
namespace {

void refit(Tree& tree, const Scene& scene) {
  const uint32_t m = static_cast<uint32_t>(tree.nodes.size());
  if (m == 0) return;
  const uint32_t tri_count = scene.triangle_count();

  // Node ids bucketed by depth, ascending within a bucket.
  const NodeDepths depths = node_depths(tree);
  const std::vector<uint32_t>& depth = depths.depth;
  const uint32_t max_depth = depths.max;
  std::vector<uint32_t> level_start(max_depth + 2, 0);
  for (uint32_t i = 0; i < m; ++i)
    if (!tree.nodes[i].is_leaf()) ++level_start[depth[i] + 1];
  for (uint32_t d = 0; d <= max_depth; ++d) level_start[d + 1] += level_start[d];
  std::vector<uint32_t> by_level(level_start.back());
  {
    std::vector<uint32_t> fill(level_start.begin(), level_start.end() - 1);
    for (uint32_t i = 0; i < m; ++i)
      if (!tree.nodes[i].is_leaf()) by_level[fill[depth[i]]++] = i;
  }

  par::for_range<uint32_t>(0, m, par::kGrainHeavy, [&](const par::Range<uint32_t>& r) {
    for (uint32_t i = r.begin(); i != r.end(); ++i) {
      Node& n = tree.nodes[i];
      if (!n.is_leaf()) continue;
      Aabb b;
      for (uint32_t k = n.first; k < n.first + n.count; ++k) {
        const uint32_t t = tree.refs[k];
        BVHLAB_CHECK_LT(t, tri_count);
        b.extend(scene.triangles[t].bounds());
      }
      n.bounds = b;
    }
  });
  for (uint32_t d = max_depth + 1; d-- > 0;) {
    par::for_range<uint32_t>(level_start[d], level_start[d + 1], par::kGrainHeavy,
                             [&](const par::Range<uint32_t>& r) {
                        for (uint32_t k = r.begin(); k != r.end(); ++k) {
                          Node& n = tree.nodes[by_level[k]];
                          n.bounds = merge(tree.nodes[n.first].bounds, tree.nodes[n.first + 1].bounds);
                        }
                      });
  }
}

struct RefitConfig {};

}  // namespace

void refit_pass(Tree& tree, const Scene& target, Executor& exec) {
  exec.run([&] { refit(tree, target); });
}

namespace {

BVHLAB_REGISTER(pass_entry<RefitConfig>(
    "refit",
    "Refit every box bottom-up to the target scene's vertices (--refit-to), same topology; spatial-split "
    "leaves get their triangles' full boxes. For coherent animation between rebuilds",
    {}, [](Tree& tree, const BuildContext& ctx, const RefitConfig&) { refit_pass(tree, ctx.scene, ctx.exec); },
    {.needs_target_scene = true}));

}  // namespace
}  // namespace bvhlab
