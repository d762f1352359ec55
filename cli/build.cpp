// `bvhlab build SCENE --builder PIPELINE`: build, time, check, write tree and JSON.
#include <iomanip>
#include <iostream>
#include <memory>
#include <sstream>

#include "cli/common.hpp"
#include "core/error.hpp"
#include "core/tree_io.hpp"
#include "datasets/scenes.hpp"
#include "measure/measure.hpp"
#include "measure/report.hpp"

namespace bvhlab::cli {
namespace {

struct BuildOptions {
  std::string scene;
  std::string pipeline;
  unsigned threads = 0;
  unsigned runs = 1;
  std::string tree_out;
  std::string json_out;
  std::string refit_to;
  // --embree-native (also time Embree's native builds, MEDIUM and HIGH) and --layout (also
  // collapse the tree to it and report it): the evaluation options build takes.
  EvalRequest eval = eval_defaults(EvalReader::Build);
  bool quiet = false;
};

void print_line(const Json& j, std::ostream& os) {
  const Json& t = j["build"]["time_ms"];
  auto ms3 = [&](const Json& m) {
    std::ostringstream s;
    s << std::fixed << std::setprecision(2) << m["median"].get<double>() << " ms (min " << m["min"].get<double>() << ", max "
      << m["max"].get<double>() << ")";
    return s.str();
  };
  os << std::fixed << std::setprecision(2) << j["scene"]["name"].get<std::string>() << "  " << j["pipeline"].get<std::string>()
     << "  triangles " << j["scene"]["triangles"].get<size_t>() - j["scene"]["excluded"].get<size_t>() << "  build "
     << ms3(t) << ", " << j["build"]["runs"].get<size_t>() << " runs, " << j["build"]["threads"].get<unsigned>()
     << " threads  SAH " << std::setprecision(3) << j["sah"]["cost"].get<double>() << "  nodes "
     << j["tree"]["nodes"].get<size_t>() << "  " << (j["valid"].get<bool>() ? "valid" : "INVALID") << "\n";
  if (j["build"].contains("embree_call_ms"))
    os << "  of which Embree's rtcBuildBVH call " << ms3(j["build"]["embree_call_ms"])
       << " (what Embree costs; the rest is bvhlab's conversion to its tree format)\n";
  if (j.contains("embree_native")) {
    const Json& e = j["embree_native"];
    std::vector<const Json*> all{&e};
    if (e.contains("other"))
      for (const Json& o : e["other"]) all.push_back(&o);
    for (const Json* q : all)
      if (q->contains("build_time_ms"))
        os << "  Embree native scene build (rtcCommitScene, " << (*q)["quality"].get<std::string>() << ") "
           << ms3((*q)["build_time_ms"]) << "\n";
  }
}

int run_build(const BuildOptions& o) {
  Pipeline::parse(o.pipeline);  // a typo in the pipeline or layout costs nothing
  Layout::parse(o.eval.spec.layout);
  const Scene scene = load_scene(o.scene, o.quiet);
  Scene target;
  if (!o.refit_to.empty()) target = load_scene(o.refit_to, o.quiet);
  MeasureSpec spec;
  spec.pipeline = o.pipeline;
  spec.threads = o.threads;
  spec.runs = o.runs;
  spec.eval = o.eval.spec;
  const Measured m = measure(spec, scene, o.refit_to.empty() ? nullptr : &target);

  if (!o.tree_out.empty()) write_file_atomic(o.tree_out, m.tree_bytes);
  if (!o.json_out.empty()) write_json(o.json_out, m.result);
  if (!o.quiet && o.json_out != "-") print_line(m.result, std::cout);
  if (!m.violations.empty()) {
    for (const auto& v : m.violations) std::cerr << "  " << v << "\n";
    throw RunFailed(o.pipeline + " on " + scene.name + ": the tree violates " + std::to_string(m.violations.size()) +
                    " invariant(s)");
  }
  return 0;
}

}  // namespace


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
  add_eval_options(a, o->eval, EvalReader::Build);
  add_quiet(a, o->quiet);
  cmd.run = [o] {
    check_output_file(o->tree_out, "--tree", false);
    check_output_file(o->json_out, "--json");
    return run_build(*o);
  };
}

}  // namespace bvhlab::cli
