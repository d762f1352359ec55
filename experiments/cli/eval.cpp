// `bvhlab eval SCENE --tree FILE`: SAH, EPO, statistics, ray sets against a reference.
#include <memory>

#include "experiments/cli/common.hpp"
#include "experiments/commands.hpp"
#include "experiments/option_ranges.hpp"
#include "traversal/exact.hpp"

namespace bvhlab::cli {

void add_eval(Commands& c) {
  auto o = std::make_shared<EvalCliOptions>();
  Command& cmd = c.add_with_scene("eval", "measure a tree: SAH, EPO, statistics, ray sets against a reference", o->scene);
  CLI::App* a = cmd.app;
  a->add_option("--tree", o->tree_in, "tree file (.bvh)")->required();
  a->add_option("--rays", o->rays, "comma-separated ray sets: primary,shadow,diffuse,ao,random");
  add_threads(a, o->threads);
  add_json(a, o->json_out);
  a->add_option("--width", o->width, "primary rays per row (and column)")->check(range_check(kWidthRange));
  a->add_option("--camera", o->camera,
                "primary camera: framed (the scene box fills the image; default) or legacy (the 45 deg view of "
                "results before it)");
  a->add_option("--ct", o->ct, "SAH cost of an inner node (default 1)")->check(range_check(kCtRange));
  a->add_option("--ci", o->ci, "SAH cost of a triangle test (default 1)")->check(range_check(kCiRange));
  a->add_flag("--epo", o->epo, "also compute EPO (slow on large scenes)");
  a->add_flag("--no-embree", o->no_embree, "skip the embree_native baseline");
  a->add_option("--debug-out", o->debug_out, "write every disagreement with the reference here");
  a->add_option("--exact-rays", o->exact_rays,
                "rays per set checked against the exact (CGAL) closest hit, evenly strided; 0: none (default " +
                    std::to_string(kDefaultExactSample) + ")")
      ->check(range_check(kExactRaysRange));
  a->add_option("--layout", o->layout,
                 "what the rays traverse: bvh2 (the tree as stored; default), bvh4, bvh8[:collapse=sah|greedy,"
                 "max_leaf_size=N,pack=4|1,ct=X,ci=Y], or Embree's own wide tree embree4, embree8[:quality=low|medium|high,"
                 "max_leaf_size=N,ct=X,ci=Y] (docs/layouts.md)");
  a->add_option("--kernel", o->kernel,
                "traversal kernel: auto (default: the fastest this CPU runs), scalar, sse4, avx2, avx512");
  a->add_option("--heatmap", o->heatmap_dir,
                "write the primary rays' per-pixel node tests, triangle tests and their sum here (.npy, .json, .png; "
                "adds primary to --rays)");
  add_quiet(a, o->quiet);
  cmd.run = [o] {
    check_output_file(o->json_out, "--json");
    check_output_dir(o->heatmap_dir, "--heatmap");
    check_output_file(o->debug_out, "--debug-out", false);
    return cmd_eval(*o);
  };
}

}  // namespace bvhlab::cli
