// Experiments (issue 5): an experiment file lists scenes, pipelines with parameter
// sweeps, thread counts, ray sets and runs; the runner expands the cross product,
// measures each configuration, and keeps one JSON per configuration so an interrupted
// sweep resumes where it stopped. Format: docs/experiments.md.
#pragma once

#include <string>
#include <vector>

#include "measure/measure.hpp"
#include "measure/report.hpp"

namespace bvhlab {

// One measurement to make: everything that identifies it, nothing that is measured.
struct RunConfig {
  size_t index = 0;  // position in the experiment's expansion order
  std::string scene;
  std::string pipeline;  // canonical: sweep values written into the stages
  unsigned threads = 0;
  unsigned runs = 1;
  // The evaluation, read through the table of evaluation options (measure/eval_options.hpp):
  // rays, width, epo, embree_native, the layout as the experiment file spells it, and
  // heatmap.dir "heatmaps" (below the output directory) where the primary rays' heatmaps
  // are asked for; every other field is EvalSpec's default.
  EvalSpec eval;
  std::string refit_to;  // animation frames: the frame this run refits to
  size_t group = 0;  // configurations differing only in layout share it (one build)

  Json key() const;            // the identity written into each run file
  std::string id() const;      // 16 hex digits of the key's hash: the run file's name
};

struct Experiment {
  std::string name;
  std::string path;
  std::vector<RunConfig> runs;  // the expanded cross product, in order
};

// Throws InputError naming the file and the field on any unknown key or bad value.
// `scenes`, when not empty, replaces the file's "scenes" (run --scene).
Experiment load_experiment(const std::string& path, const std::vector<std::string>& scenes = {});

struct RunnerOptions {
  std::string out_dir;
  std::vector<std::string> scenes;  // --scene (repeatable): instead of the experiment's
  unsigned shard = 1, shards = 1;  // --shard I/N: runs whose group % N == I-1
  bool quiet = false;
  bool dry_run = false;  // list the configurations, measure nothing
};

int cmd_run(const std::string& experiment_path, const RunnerOptions& o);
int cmd_merge(const std::vector<std::string>& dirs, const std::string& out_dir);

// The `I/N` of --shard; throws InputError.
void parse_shard(const std::string& text, unsigned& shard, unsigned& shards);

}  // namespace bvhlab
