// The `bvhlab` command line (SPEC section 3). Each subcommand is a small function
// over the library; this file only parses arguments, maps errors to exit codes
// (0 ok, 1 a run failed its own checks, 2 bad input or usage) and prints.
#include "experiments/cli.hpp"

#include <CLI/CLI.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <iomanip>
#include <iostream>
#include <sstream>

#include "builders/builder.hpp"
#include "core/error.hpp"
#include "core/tree_io.hpp"
#include "datasets/scenes.hpp"
#include "experiments/advise.hpp"
#include "experiments/commands.hpp"
#include "experiments/report.hpp"
#include "experiments/runner.hpp"
#include "experiments/stress.hpp"
#include "experiments/summary.hpp"

namespace bvhlab {
namespace {

int cmd_builders() {
  for (const RegistryEntry& e : Registry::instance().entries()) {
    std::cout << (e.is_pass ? "pass    " : "builder ") << e.name << "\n    " << e.summary << "\n";
    for (const ParamSpec& p : e.params)
      std::cout << "    " << std::left << std::setw(16) << p.name << " default " << std::setw(8) << p.default_value
                << " range " << std::setw(16) << p.range << " " << p.doc << "\n";
  }
  return 0;
}

int cmd_scenes(bool defaults_only) {
  if (defaults_only) {
    for (const auto& s : default_scenes()) std::cout << s << "\n";
    return 0;
  }
  std::cout << "Default scenes (tests and benchmarks): ";
  const auto d = default_scenes();
  for (size_t i = 0; i < d.size(); ++i) std::cout << (i ? ", " : "") << d[i];
  std::cout << "\n\nAny scene may take @subdiv=K (Loop subdivision) and @lod=R (decimation to a fraction R).\n"
               "Files: *.off *.obj *.ply *.stl *.om (OpenMesh).\n\n";
  for (const auto& s : builtin_scenes()) std::cout << std::left << std::setw(34) << s.name << " " << s.summary << "\n";
  return 0;
}

int cmd_info(const std::string& arg, bool json) {
  const Scene scene = load_scene(arg);
  const Json j = scene_json(scene);
  if (json) {
    write_json("-", j);
    return 0;
  }
  const Aabb b = scene.bounds();
  std::cout << "scene     " << scene.name << "\n"
            << "triangles " << scene.triangle_count() << "\n"
            << "excluded  " << scene.excluded.size() << " (non-finite vertices)\n"
            << "hash      " << hash_hex(scene_hash(scene)) << "\n";
  if (b.is_empty()) std::cout << "bounds    (empty)\n";
  else
    std::cout << std::setprecision(7) << "bounds    [" << b.min.x << ", " << b.min.y << ", " << b.min.z << "] .. ["
              << b.max.x << ", " << b.max.y << ", " << b.max.z << "]\n";
  return 0;
}

int cmd_check(const std::string& scene_arg, const std::string& tree_path, uint32_t max_leaf) {
  const Scene scene = load_scene(scene_arg);
  const TreeFile f = read_tree(tree_path);
  expect_tree_matches(f, scene, tree_path);
  const auto v = check_tree(f.tree, scene, max_leaf);
  if (v.empty()) {
    std::cout << tree_path << ": valid (" << f.tree.nodes.size() << " nodes, " << f.tree.refs.size() << " references)\n";
    return 0;
  }
  std::cout << tree_path << ": " << v.size() << " invariant violation(s)\n";
  for (const auto& line : v) std::cout << "  " << line << "\n";
  return 1;
}

}  // namespace

int cli_main(int argc, char** argv) {
  CLI::App app{"bvhlab: build and judge bounding volume hierarchies for ray tracing"};
  app.require_subcommand(1);
  app.fallthrough(false);

  app.add_subcommand("builders", "every builder and pass, with its parameters and defaults");

  auto* scenes = app.add_subcommand("scenes", "the built-in scene names");
  bool defaults_only = false;
  scenes->add_flag("--defaults", defaults_only, "only the default scenes, one per line");

  auto* info = app.add_subcommand("info", "triangles, excluded, bounds, hash of a scene");
  std::string info_scene;
  bool info_json = false;
  info->add_option("SCENE", info_scene, "path, cgal:NAME or proc:NAME[:k=v,...], with @subdiv=K / @lod=R")->required();
  info->add_flag("--json", info_json, "print the scene object of the result JSON instead");

  auto* check = app.add_subcommand("check", "verify the invariants of SPEC section 2; exit 1 listing any violation");
  std::string check_scene, check_tree_path;
  uint32_t check_max_leaf = 0;
  check->add_option("SCENE", check_scene, "the scene the tree was built for")->required();
  check->add_option("--tree", check_tree_path, "tree file (.bvh)")->required();
  check->add_option("--max-leaf-size", check_max_leaf, "also check that no leaf is larger (0: don't)");

  BuildOptions bo;
  auto* build = app.add_subcommand("build", "build a tree with a PIPELINE, time it, check it, write tree and JSON");
  build->add_option("SCENE", bo.scene, "scene argument")->required();
  build->add_option("--builder", bo.pipeline, "builder[:k=v,...][+pass[:k=v,...]]... (see `bvhlab builders`)")->required();
  build->add_option("--threads", bo.threads, "threads (default: all cores)")->check(CLI::Range(1, 1024));
  build->add_option("--runs", bo.runs, "timed builds (median/min/max reported; one untimed warm-up when > 1)")
      ->check(CLI::Range(1, 1000));
  build->add_option("--tree", bo.tree_out, "write the tree file here");
  build->add_option("--json", bo.json_out, "write the result JSON here ('-' = stdout)");
  build->add_option("--refit-to", bo.refit_to, "scene the refit pass moves the tree to");
  build->add_flag("--embree-native", bo.embree_native,
                  "also time Embree's own scene build (rtcCommitScene, MEDIUM and HIGH), as many runs: embree_native");
  build->add_flag("--quiet", bo.quiet, "no table on stdout");

  EvalCliOptions eo;
  auto* eval = app.add_subcommand("eval", "measure a tree: SAH, EPO, statistics, ray sets against a reference");
  eval->add_option("SCENE", eo.scene, "scene argument")->required();
  eval->add_option("--tree", eo.tree_in, "tree file (.bvh)")->required();
  eval->add_option("--rays", eo.rays, "comma-separated ray sets: primary,shadow,diffuse,ao,random");
  eval->add_option("--threads", eo.threads, "threads (default: all cores)")->check(CLI::Range(1, 1024));
  eval->add_option("--json", eo.json_out, "write the result JSON here ('-' = stdout)");
  eval->add_option("--width", eo.width, "primary rays per row (and column)")->check(CLI::Range(1, 8192));
  eval->add_option("--camera", eo.camera,
                   "primary camera: framed (the scene box fills the image; default) or legacy (the 45 deg view of "
                   "results before it)");
  eval->add_option("--ct", eo.ct, "SAH cost of an inner node (default 1)");
  eval->add_option("--ci", eo.ci, "SAH cost of a triangle test (default 1)");
  eval->add_flag("--epo", eo.epo, "also compute EPO (slow on large scenes)");
  eval->add_flag("--no-embree", eo.no_embree, "skip the embree_native baseline");
  eval->add_option("--debug-out", eo.debug_out, "write every disagreement with the reference here");
  eval->add_option("--exact-rays", eo.exact_rays,
                   "rays per set checked against the exact (CGAL) closest hit, evenly strided; 0: none (default " +
                       std::to_string(kDefaultExactSample) + ")")
      ->check(CLI::Range(0u, 1u << 24));
  eval->add_flag("--quiet", eo.quiet, "no table on stdout");

  std::string exp_path, shard_text = "1/1";
  RunnerOptions ro;
  auto* run = app.add_subcommand("run", "run an experiment (a sweep); resumable; writes DIR/results.json");
  run->add_option("EXPERIMENT", exp_path, "experiment file (.json), see docs/experiments.md")->required();
  run->add_option("--out", ro.out_dir, "output directory")->required();
  run->add_option("--shard", shard_text, "run only slice I of N (1-based), for batch schedulers");
  run->add_option("--scene", ro.scenes, "run on this scene instead of the experiment's scenes (repeat for several)");
  run->add_flag("--quiet", ro.quiet, "no progress line, no table");

  std::vector<std::string> merge_dirs;
  std::string merge_out;
  auto* merge = app.add_subcommand("merge", "join the results of shards into one results.json");
  merge->add_option("DIR", merge_dirs, "shard output directories")->required();
  merge->add_option("--out", merge_out, "output directory")->required();

  std::string plot_in, plot_out;
  auto* plot = app.add_subcommand("plot", "charts (PNG and SVG) of a results.json");
  plot->add_option("RESULTS", plot_in, "DIR/results.json")->required();
  plot->add_option("--out", plot_out, "output directory")->required();

  std::string summary_in;
  auto* summary = app.add_subcommand("summary", "the plain-text table of a results.json");
  summary->add_option("RESULTS", summary_in, "DIR/results.json, or one result of build/eval --json")->required();
  bool summary_markdown = false;
  summary->add_flag("--markdown", summary_markdown, "a Markdown table (one Mrays/s column per ray set)");

  StressOptions so;
  auto* stress = app.add_subcommand("stress", "every builder and pass on the robustness corpus, each in a child process");
  stress->add_option("--scene", so.scenes, "only these scenes (repeatable; default: the corpus)");
  stress->add_option("--builder", so.pipelines, "only these pipelines (repeatable; default: every builder and pass)");
  stress->add_option("--timeout", so.timeout_s, "seconds per case before it counts as a timeout")->check(CLI::Range(0.1, 86400.0));
  stress->add_option("--threads", so.threads, "threads per case (default: all cores)")->check(CLI::Range(1, 1024));
  stress->add_option("--json", so.json_out, "write the outcome matrix here");
  stress->add_option("--markdown", so.markdown_out, "write the matrix as a Markdown table here");
  stress->add_flag("--quiet", so.quiet, "no progress, no table");

  AdviseCliOptions ao;
  auto* advise = app.add_subcommand("advise", "cheapest pipeline for a ray budget: build + N x per-ray cost, measured on a sample");
  advise->add_option("SCENE", ao.scene, "scene argument")->required();
  advise->add_option("--rays", ao.rays, "rays to be traced: a count, k/M/G suffixes allowed (2.1M)")->required();
  advise->add_option("--ray-set", ao.options.ray_set, "the kind of rays: primary, shadow, diffuse, ao, random");
  advise->add_option("--builders", ao.pipelines, "comma-separated pipelines (default: every builder, lbvh+treelet, binned_sah+treelet)");
  advise->add_flag("--all", ao.all, "also sweep_sah and embree_high on scenes above 200k triangles");
  advise->add_option("--threads", ao.options.threads, "build threads (default: all cores); tracing is timed on 1 thread")
      ->check(CLI::Range(1, 1024));
  advise->add_option("--sample-width", ao.options.sample_width, "the sample: this many primary rays per side (default 64)")
      ->check(CLI::Range(1, 4096));
  advise->add_flag("--no-cache", [&](int64_t) { ao.options.cache = false; }, "measure again, ignoring cached measurements");
  advise->add_option("--json", ao.json_out, "write the advice (bvhlab.advice/1) here ('-' = stdout)");
  advise->add_flag("--quiet", ao.quiet, "no table on stdout");

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);  // prints help or the error
    return rc == 0 ? 0 : 2;
  }

  try {
    if (app.got_subcommand("builders")) return cmd_builders();
    if (app.got_subcommand("scenes")) return cmd_scenes(defaults_only);
    if (app.got_subcommand("info")) return cmd_info(info_scene, info_json);
    if (app.got_subcommand("check")) return cmd_check(check_scene, check_tree_path, check_max_leaf);
    if (app.got_subcommand("build")) return cmd_build(bo);
    if (app.got_subcommand("eval")) return cmd_eval(eo);
    if (app.got_subcommand("run")) {
      parse_shard(shard_text, ro.shard, ro.shards);
      return cmd_run(exp_path, ro);
    }
    if (app.got_subcommand("merge")) return cmd_merge(merge_dirs, merge_out);
    if (app.got_subcommand("plot")) return cmd_plot(plot_in, plot_out);
    if (app.got_subcommand("summary")) return cmd_summary(summary_in, summary_markdown);
    if (app.got_subcommand("stress")) return cmd_stress(so);
    if (app.got_subcommand("advise")) return cmd_advise(ao);
  } catch (const InputError& e) {
    std::cerr << "bvhlab: error: " << e.what() << "\n";
    return 2;
  } catch (const RunFailed& e) {
    std::cerr << "bvhlab: run failed: " << e.what() << "\n";
    return 1;
  } catch (const std::exception& e) {
    std::cerr << "bvhlab: internal error: " << e.what() << "\n";
    return 1;
  }
  return 2;
}

}  // namespace bvhlab
