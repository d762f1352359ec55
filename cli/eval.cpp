// `bvhlab eval SCENE --tree FILE`: SAH, EPO, statistics, ray sets against a reference.
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <memory>

#include "cli/common.hpp"
#include "core/error.hpp"
#include "core/tree_io.hpp"
#include "datasets/scenes.hpp"
#include "measure/heatmap.hpp"
#include "measure/measure.hpp"
#include "measure/report.hpp"
#include "measure/option_ranges.hpp"
#include "traversal/exact.hpp"
#include "traversal/traverse_wide.hpp"

namespace bvhlab::cli {
namespace {

struct EvalCliOptions {
  std::string scene;
  std::string tree_in;
  std::string rays = "primary,diffuse";
  unsigned threads = 0;
  unsigned width = 256;
  float ct = 1.f, ci = 1.f;  // for SAH and EPO: a tree file does not record its builder's
  bool epo = false;
  bool no_embree = false;
  std::string json_out;
  std::string debug_out;
  uint32_t exact_rays = kDefaultExactSample;
  std::string camera = "framed";  // parsed by parse_camera (traversal/rays.hpp)
  std::string layout = "bvh2";
  std::string kernel;             // empty: the fastest this CPU runs
  std::string heatmap_dir;        // --heatmap: the primary rays' heatmaps go here
  bool quiet = false;
};

int run_eval(const EvalCliOptions& o) {
  std::vector<std::string> sets = split_list(o.rays);
  // The result then reports the primary rays too, so the heatmap's sums can be checked
  // against its means.
  const bool heatmap = !o.heatmap_dir.empty();
  if (heatmap && add_primary_rays(sets) && !o.quiet)
    std::cerr << "bvhlab: note: --heatmap adds the primary rays to --rays\n";
  const CameraKind camera = parse_camera(o.camera);  // before the scene: a typo costs nothing
  const Layout layout = Layout::parse(o.layout);
  if (layout.config.width != 2) pick_kernel(int(layout.config.width), o.kernel);
  HeatmapSpec hm;
  if (heatmap) {
    hm = {o.heatmap_dir, std::filesystem::path(o.tree_in).stem().string(), o.tree_in, "--heatmap", ""};
    // Before the scene loads, by the scene's name as given (the hash is checked once it
    // is loaded, in add_evaluation).
    check_heatmap_source(hm, {o.scene, "", "file:" + o.tree_in, o.tree_in, o.layout, to_string(camera), o.width, o.width});
  }
  const Scene scene = load_scene(o.scene, o.quiet);
  const TreeFile f = read_tree(o.tree_in);
  expect_tree_matches(f, scene, o.tree_in);
  EvalSpec spec;
  spec.rays = sets;
  spec.width = o.width;
  spec.epo = o.epo;
  spec.embree_native = !o.no_embree;
  spec.debug_out = o.debug_out;
  spec.exact_rays = o.exact_rays;
  spec.camera = camera;
  spec.layout = o.layout;
  spec.kernel = o.kernel;
  spec.heatmap = hm;
  const EvalRun run = eval_tree(scene, f.tree, "file:" + o.tree_in, o.tree_in, spec, o.threads, o.ct, o.ci);
  const Json& j = run.result;
  if (!run.violations.empty()) {
    if (!o.json_out.empty()) write_json(o.json_out, j);
    for (const auto& v : run.violations) std::cerr << "  " << v << "\n";
    run.throw_if_invalid(o.tree_in);
  }
  if (!o.json_out.empty()) write_json(o.json_out, j);
  if (!o.quiet && o.json_out != "-") {
    std::cout << scene.name << "  " << o.tree_in << "  SAH " << std::fixed << std::setprecision(3)
              << j["sah"]["cost"].get<double>();
    if (j.contains("epo")) std::cout << "  EPO " << j["epo"]["cost"].get<double>();
    std::cout << "\n";
    if (j.contains("rays"))
      for (auto& [name, s] : j["rays"].items()) {
        std::cout << "  " << std::left << std::setw(8) << name << std::right << " rays " << std::setw(8)
                  << s["count"].get<uint64_t>() << "  hits " << std::setw(8) << s["hits"].get<uint64_t>()
                  << "  nodes/ray " << std::setprecision(1) << std::setw(6) << s["node_tests"]["mean"].get<double>()
                  << "  tris/ray " << std::setw(6) << s["tri_tests"]["mean"].get<double>() << "  agree "
                  << std::setprecision(6) << s["agree_with_reference"].get<double>() << " (" << s["reference"].get<std::string>()
                  << ")  " << std::setprecision(2) << s["mrays_per_s"].get<double>() << " Mrays/s";
        if (j.contains("embree_native") && j["embree_native"]["rays"].contains(name)) {
          const Json& e = j["embree_native"]["rays"][name];
          if (e["mrays_per_s"].is_null())
            std::cout << "  embree refused every ray";
          else
            std::cout << "  embree " << e["mrays_per_s"].get<double>() << " Mrays/s"
                      << (e["partly_refused"].get<bool>()
                              ? " (of the " + std::to_string(s["count"].get<uint64_t>() - e["refused"].get<uint64_t>()) +
                                    " rays it traced; it refused " + std::to_string(e["refused"].get<uint64_t>()) + ")"
                              : "");
        }
        std::cout << "\n";
      }
    if (heatmap) {
      const std::string stem = heatmap_stem(scene.name, spec.heatmap.label, o.layout);
      std::cout << "  heatmaps " << (std::filesystem::path(o.heatmap_dir) / stem).string()
                << ".{node_tests,tri_tests,total_tests}.{npy,json,png}\n";
    }
  }
  run.throw_if_hits_disagree(scene.name);
  return 0;
}

}  // namespace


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
    return run_eval(*o);
  };
}

}  // namespace bvhlab::cli
