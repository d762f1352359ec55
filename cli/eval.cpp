// `bvhlab eval SCENE --tree FILE`: SAH, EPO, statistics, ray sets against a reference.
#include <filesystem>
#include <iomanip>
#include <sstream>
#include <iostream>
#include <memory>

#include "cli/common.hpp"
#include "core/error.hpp"
#include "core/tree_io.hpp"
#include "datasets/scenes.hpp"
#include "measure/heatmap.hpp"
#include "measure/measure.hpp"
#include "measure/report.hpp"

namespace bvhlab::cli {
namespace {

// " [slowest-fastest]" of a rate range, the spread over the timed runs.
std::string eval_rate_spread(const Json& range) {
  if (!range.is_object() || !range.value("slowest", Json()).is_number() || !range.value("fastest", Json()).is_number())
    return "";
  std::ostringstream os;
  os << std::fixed << std::setprecision(2) << " [" << range["slowest"].get<double>() << "-"
     << range["fastest"].get<double>() << "]";
  return os.str();
}

struct EvalCliOptions {
  std::string scene;
  std::string tree_in;
  std::string json_out;
  // The command's own: no table on stdout, no note, no scene loader warnings. It is not
  // the evaluation's quiet (Python's alone, measure/eval_options.hpp): bvhlab eval always
  // warns of rays that disagree with the reference.
  bool quiet = false;
  EvalRequest eval = eval_defaults(EvalReader::Eval);  // every other option
};

int run_eval(EvalCliOptions& o) {
  EvalRequest& r = o.eval;
  if (check_eval_request(r, EvalReader::Eval) && !o.quiet)
    std::cerr << "bvhlab: note: --heatmap adds the primary rays to --rays\n";
  const EvalSpec& spec = r.spec;
  const bool heatmap = !spec.heatmap.dir.empty();
  if (heatmap) {
    name_heatmaps(r.spec.heatmap, o.tree_in, "");
    // Before the scene loads, by the scene's name as given (the hash is checked once it
    // is loaded, in add_evaluation).
    check_heatmap_source(spec.heatmap, {o.scene, "", "file:" + o.tree_in, o.tree_in, spec.layout,
                                        camera_label(spec.camera, spec.camera_pose), spec.width, spec.width});
  }
  const Scene scene = load_scene(o.scene, o.quiet);
  const TreeFile f = read_tree(o.tree_in);
  expect_tree_matches(f, scene, o.tree_in);
  const EvalRun run = eval_tree(scene, f.tree, "file:" + o.tree_in, o.tree_in, spec, r.threads, r.ct, r.ci);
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
                  << ")  " << std::setprecision(2) << s["mrays_per_s"].get<double>() << " Mrays/s"
                  << eval_rate_spread(s["mrays_per_s_range"]);
        if (j.contains("embree_native") && j["embree_native"]["rays"].contains(name)) {
          const Json& e = j["embree_native"]["rays"][name];
          if (e["mrays_per_s"].is_null())
            std::cout << "  embree refused every ray";
          else
            std::cout << "  embree " << e["mrays_per_s"].get<double>() << " Mrays/s" << eval_rate_spread(e["mrays_per_s_range"])
                      << (e["partly_refused"].get<bool>()
                              ? " (of the " + std::to_string(s["count"].get<uint64_t>() - e["refused"].get<uint64_t>()) +
                                    " rays it traced; it refused " + std::to_string(e["refused"].get<uint64_t>()) + ")"
                              : "");
        }
        std::cout << "\n";
      }
    // Embree's other accelerators: memory, build and each set's rate.
    if (j.contains("embree_native") && j["embree_native"].contains("accels"))
      for (const Json& a : j["embree_native"]["accels"]) {
        std::cout << "  embree " << a["accel"].get<std::string>() << "  memory " << std::setprecision(1)
                  << a.value("memory_bytes", 0.0) / 1048576.0 << " MiB  build " << a.value("build_ms", 0.0) << " ms";
        for (auto& [name, e] : a["rays"].items())
          if (!e["mrays_per_s"].is_null())
            std::cout << "  " << name << " " << std::setprecision(2) << e["mrays_per_s"].get<double>() << " Mrays/s";
        std::cout << "\n";
      }
    if (heatmap) {
      const std::string stem = heatmap_stem(scene.name, spec.heatmap.label, spec.layout);
      std::cout << "  heatmaps " << (std::filesystem::path(spec.heatmap.dir) / stem).string()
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
  add_json(a, o->json_out);
  add_eval_options(a, o->eval, EvalReader::Eval);
  add_quiet(a, o->quiet);
  cmd.run = [o] {
    check_output_file(o->json_out, "--json");
    return run_eval(*o);
  };
}

}  // namespace bvhlab::cli
