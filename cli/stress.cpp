// `bvhlab stress`: every builder and pass on the robustness corpus, crash-isolated.
#include <memory>

#include "datasets/scenes.hpp"
#include "cli/common.hpp"
#include "tools/stress.hpp"

namespace bvhlab::cli {

void add_stress(Commands& c) {
  Command& cmd = c.add("stress", "every builder and pass on the robustness corpus, each in a child process");
  auto o = std::make_shared<StressOptions>();
  CLI::App* a = cmd.app;
  a->add_option("--scene", o->scenes, "only these scenes (repeatable; default: the corpus)");
  a->add_option("--builder", o->pipelines, "only these pipelines (repeatable; default: every builder and pass)");
  a->add_option("--timeout", o->timeout_s, "seconds per case before it counts as a timeout")->check(CLI::Range(0.1, 86400.0));
  add_threads(a, o->threads, "threads per case");
  a->add_option("--json", o->json_out, "write the outcome matrix here");
  a->add_option("--markdown", o->markdown_out, "write the matrix as a Markdown table here");
  add_quiet(a, o->quiet, "no progress, no table");
  cmd.run = [o] {
    check_output_file(o->json_out, "--json", false);
    check_output_file(o->markdown_out, "--markdown", false);
    // A scene that cannot be resolved is a usage error, not a case that "failed clearly".
    for (const auto& s : o->scenes) resolve_scene(s);
    return cmd_stress(*o);
  };
}

}  // namespace bvhlab::cli
