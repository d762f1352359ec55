// `bvhlab plot RESULTS --out DIR`: charts through experiments/plot.py.
#include <memory>

#include "experiments/cli/common.hpp"
#include "experiments/runner.hpp"

namespace bvhlab::cli {

void add_plot(Commands& c) {
  Command& cmd = c.add("plot", "charts (PNG and SVG) of a results.json, a build/eval --json result or an advise --json file");
  struct Opts {
    std::string in, out;
  };
  auto o = std::make_shared<Opts>();
  cmd.app->add_option("RESULTS", o->in, "DIR/results.json, a result of build/eval --json, or advise --json output")
      ->required();
  cmd.app->add_option("--out", o->out, "output directory")->required();
  cmd.run = [o] {
    check_output_dir(o->out, "--out");
    return cmd_plot(o->in, o->out);
  };
}

}  // namespace bvhlab::cli
