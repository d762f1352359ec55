// docs/library.md's example: bvhlab as a C++ library. It loads a scene, builds a tree
// with two builders through their typed APIs, runs a pass, checks the invariants,
// and measures SAH and rays; it exits 1 if a tree is invalid. The tests build and run it.
#include <cstdio>
#include <utility>

#include "builders/binned_sah.hpp"
#include "builders/lbvh.hpp"
#include "builders/treelet.hpp"
#include "core/executor.hpp"
#include "core/tree.hpp"
#include "datasets/scenes.hpp"
#include "metrics/sah.hpp"
#include "traversal/eval.hpp"

int main(int argc, char** argv) {
  using namespace bvhlab;
  const Scene scene = load_scene(argc > 1 ? argv[1] : "cgal:bunny00");
  const BuildInput input = make_build_input(scene);  // boxes and centroids of the included triangles
  Executor exec(2);                                    // every builder runs in this executor's threads

  BinnedSahConfig binned;  // defaults as `bvhlab builders` prints them
  binned.bins = 16;
  const Tree a = build_binned_sah(input, binned, exec);

  LbvhConfig morton;
  Tree b = build_lbvh(input, morton, exec);
  treelet_pass(b, morton.common, TreeletConfig{}, exec);  // lbvh+treelet

  int failures = 0;
  const std::pair<const char*, const Tree*> trees[] = {{"binned_sah:bins=16", &a}, {"lbvh+treelet", &b}};
  for (const auto& [name, tree] : trees) {
    const auto violations = check_tree(*tree, scene, binned.common.max_leaf_size);
    failures += !violations.empty();
    EvalOptions eo;
    eo.rays.width = eo.rays.height = 64;
    eo.embree_native = false;
    eo.timing_repeats = 1;
    const EvalResult r = evaluate(scene, *tree, {"primary"}, eo);
    const RaySetEval& p = r.rays.at(0);
    std::printf("%-20s %zu nodes  SAH %.3f  %s  primary: %.1f nodes/ray, %.2f hit, agree %.4f\n", name,
                tree->nodes.size(), sah_cost(*tree).cost, violations.empty() ? "valid" : "INVALID",
                p.node_tests.mean, double(p.hits) / double(p.count), p.agree_with_reference);
  }
  return failures ? 1 : 0;
}
