// `bvhlab run EXPERIMENT --out DIR`: a sweep; resumable; writes DIR/results.json and results.csv.
#include <memory>

#include "cli/common.hpp"
#include "experiments/runner.hpp"

namespace bvhlab::cli {

void add_run(Commands& c) {
  Command& cmd = c.add("run", "run an experiment (a sweep); resumable; writes DIR/results.json and DIR/results.csv");
  struct Opts {
    std::string experiment, shard = "1/1";
    RunnerOptions runner;
  };
  auto o = std::make_shared<Opts>();
  CLI::App* a = cmd.app;
  a->add_option("EXPERIMENT", o->experiment, "experiment file (.json), see docs/experiments.md")->required();
  a->add_option("--out", o->runner.out_dir, "output directory (required unless --dry-run)");
  a->add_option("--shard", o->shard, "run only slice I of N (1-based), for batch schedulers");
  a->add_flag("--dry-run", o->runner.dry_run, "check the experiment and list its configurations; measure nothing");
  a->add_option("--scene", o->runner.scenes, "run on this scene instead of the experiment's scenes (repeat for several)");
  add_quiet(a, o->runner.quiet, "no progress line, no table");
  cmd.run = [o] {
    parse_shard(o->shard, o->runner.shard, o->runner.shards);
    if (!o->runner.dry_run) check_output_dir(o->runner.out_dir, "--out");
    return cmd_run(o->experiment, o->runner);
  };
}

}  // namespace bvhlab::cli
