// `bvhlab check SCENE --tree FILE`: the invariants of the tree format; exit 1 listing
// every violation.
#include <iostream>
#include <memory>

#include "core/check_tree.hpp"
#include "core/tree_io.hpp"
#include "datasets/scenes.hpp"
#include "cli/common.hpp"

namespace bvhlab::cli {

void add_check(Commands& c) {
  struct Opts {
    std::string scene, tree;
    uint32_t max_leaf = 0;
  };
  auto o = std::make_shared<Opts>();
  Command& cmd = c.add_with_scene(
      "check", "verify the tree file's invariants (docs/tree-format.md); exit 1 listing any violation", o->scene,
      "the scene the tree was built for");
  cmd.app->add_option("--tree", o->tree, "tree file (.bvh)")->required();
  cmd.app->add_option("--max-leaf-size", o->max_leaf, "also check that no leaf is larger (0: don't)");
  cmd.run = [o] {
    const Scene scene = load_scene(o->scene);
    const TreeFile f = read_tree(o->tree);
    expect_tree_matches(f, scene, o->tree);
    const auto v = check_tree(f.tree, scene, o->max_leaf);
    if (v.empty()) {
      std::cout << o->tree << ": valid (" << f.tree.nodes.size() << " nodes, " << f.tree.refs.size() << " references)\n";
      return 0;
    }
    std::cout << o->tree << ": " << v.size() << " invariant violation(s)\n";
    for (const auto& line : v) std::cout << "  " << line << "\n";
    return 1;
  };
}

}  // namespace bvhlab::cli
