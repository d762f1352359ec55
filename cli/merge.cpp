// `bvhlab merge DIR... --out DIR`: joins the results of shards.
#include "cli/common.hpp"
#include "experiments/runner.hpp"

namespace bvhlab::cli {

void add_merge(Commands& c) {
  c.add_inputs_to_dir("merge", "join the results of shards into one results.json", "DIR", "shard output directories",
                      cmd_merge);
}

}  // namespace bvhlab::cli
