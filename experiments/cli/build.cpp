// `bvhlab build SCENE --builder PIPELINE`: build, time, check, write tree and JSON.
#include <memory>

#include "experiments/cli/common.hpp"
#include "experiments/commands.hpp"

namespace bvhlab::cli {

void add_build(Commands& c) {
  auto o = std::make_shared<BuildOptions>();
  Command& cmd = c.add_with_scene("build", "build a tree with a PIPELINE, time it, check it, write tree and JSON", o->scene);
  CLI::App* a = cmd.app;
  a->add_option("--builder", o->pipeline, "builder[:k=v,...][+pass[:k=v,...]]... (see `bvhlab builders`)")->required();
  add_threads(a, o->threads);
  a->add_option("--runs", o->runs, "timed builds (median/min/max reported; one untimed warm-up when > 1)")
      ->check(CLI::Range(1, 1000));
  a->add_option("--tree", o->tree_out, "write the tree file here");
  add_json(a, o->json_out);
  a->add_option("--refit-to", o->refit_to, "scene the refit pass moves the tree to");
  a->add_flag("--embree-native", o->embree_native,
              "also time Embree's own scene build (rtcCommitScene, MEDIUM and HIGH), as many runs: embree_native");
  a->add_option("--layout", o->layout,
                 "also collapse the tree to a layout and report it: bvh2 (default), bvh4, bvh8[:collapse=sah|greedy,...]");
  add_quiet(a, o->quiet);
  cmd.run = [o] {
    check_output_file(o->tree_out, "--tree", false);
    check_output_file(o->json_out, "--json");
    return cmd_build(*o);
  };
}

}  // namespace bvhlab::cli
