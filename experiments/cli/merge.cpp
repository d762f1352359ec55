// `bvhlab merge DIR... --out DIR`: joins the results of shards.
#include <memory>

#include "experiments/cli/common.hpp"
#include "experiments/runner.hpp"

namespace bvhlab::cli {

void add_merge(Commands& c) {
  Command& cmd = c.add("merge", "join the results of shards into one results.json");
  struct Opts {
    std::vector<std::string> dirs;
    std::string out;
  };
  auto o = std::make_shared<Opts>();
  cmd.app->add_option("DIR", o->dirs, "shard output directories")->required();
  cmd.app->add_option("--out", o->out, "output directory")->required();
  cmd.run = [o] {
    check_output_dir(o->out, "--out");
    return cmd_merge(o->dirs, o->out);
  };
}

}  // namespace bvhlab::cli
