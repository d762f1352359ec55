// The measuring library: scene -> build -> layout -> evaluate -> result JSON, one
// producer of it for the CLI (cli/), the sweep runner (experiments/), the tools (tools/)
// and the Python module (python/).
#pragma once

#include <stdexcept>
#include <memory>
#include <string>
#include <vector>

#include "builders/builder.hpp"
#include "layouts/layout.hpp"
#include "core/scene.hpp"
#include "core/tree.hpp"
#include "measure/heatmap.hpp"
#include "measure/report.hpp"
#include "traversal/eval.hpp"
#include "traversal/exact.hpp"
#include "traversal/rays.hpp"

namespace bvhlab {

// What to measure about a tree once it exists.
struct EvalSpec {
  std::vector<std::string> rays;  // ray set names; empty: no traversal
  unsigned width = 256;           // primary rays per side
  bool epo = false;
  bool embree_native = false;     // Embree's own BVH on the same rays, beside ours
  std::string debug_out;          // where to list disagreements with the reference
  // How the caller's user asks for that list, for the warning when debug_out is empty:
  // the CLI's option, Python's argument, or what to run after an experiment.
  std::string debug_hint = "--debug-out FILE";
  std::string trace_runs_hint = "--trace-runs N";  // likewise for the timing warning
  uint32_t exact_rays = kDefaultExactSample;  // rays per set checked exactly (traversal/exact.hpp); 0: none
  uint32_t trace_runs = 5;        // timed trace runs per ray set and thread count, after a warm-up
  CameraKind camera = CameraKind::Framed;     // the primary camera (traversal/rays.hpp)
  CameraPose camera_pose;                     // camera == Placed: the user's eye, target, up, fov
  std::string layout = "bvh2";    // what the rays traverse (layouts/layout.hpp): bvh2, bvh4, bvh8[:k=v,...]
  std::string kernel;             // empty: the fastest this CPU runs for the layout's width
  HeatmapSpec heatmap;            // heatmap.dir set: the primary rays' heatmaps (rays must hold primary)
  bool quiet = false;             // no warnings about disagreeing rays on stderr (the Python module's quiet=True)
  // A traversal of the caller's own (a C++ program's: docs/library.md), traced and
  // judged in place of the layout's kernel; the layout block still describes `layout`.
  const RayTracer* tracer = nullptr;
  // A ray file's rays (traversal/ray_file.hpp), traced as the set "file" after the named
  // sets: read from ray_file by check_eval_request, or given by Python as an array.
  std::shared_ptr<const RaySet> file_rays;
  std::string ray_file;   // eval --ray-file: the .npy to read
  std::string ray_query;  // closest (default) or any: the file's query
  // Embree's triangle accelerators timed beside its default (embree_native.accels),
  // comma-separated as given, and as checked names.
  std::string embree_accel;
  std::vector<std::string> embree_accels;
  std::string hits_out;   // each traced set's answers (.npy; STEM.<set>.npy when several)
};

struct MeasureSpec {
  std::string pipeline;
  unsigned threads = 0;
  unsigned runs = 1;
  EvalSpec eval;  // eval.embree_native also times Embree's native builds (embree_native_builds)
  // Native builds measured already for this scene, thread count and runs (the runner
  // measures them once per scene); null: measure() times them when asked.
  const Json* native_builds = nullptr;
  // What the caller's user calls the pipeline and the refit target, for messages: the
  // CLI's options, or the Python module's arguments.
  std::string pipeline_option = "--builder";
  std::string refit_option = "--refit-to";
};

struct Measured {
  Json result;
  Tree tree;
  std::string tree_bytes;
  std::vector<std::string> violations;
  CommonConfig common;  // the pipeline's max_leaf_size, ct and ci, as parsed
};

// Builds `spec.pipeline` on `scene` (`runs` timed builds after a warm-up, trees
// compared byte for byte), checks, measures, evaluates. Throws InputError on bad
// input and RunFailed on a nondeterministic build; an invalid tree is reported in the
// result (valid: false, violations) for the caller to act on.
Measured measure(const MeasureSpec& spec, const Scene& scene, const Scene* refit_to = nullptr);

// Embree's own scene builds (rtcCommitScene) at MEDIUM, with HIGH under "other": each a
// warm-up build and `runs` timed ones on `threads` threads (the embree_native block).
Json embree_native_builds(const Scene& scene, unsigned threads, unsigned runs);

// Adds sah/tree/epo/rays/embree_native for an existing tree to `j`.
void add_tree_metrics(Json& j, const Scene& scene, const Tree& tree, float ct, float ci);
// The wide tree of a wide layout (InputError for bvh2): its registry entry's make
// (layouts/layout.hpp), the collapse of `tree` or Embree's own wide tree of `scene`.
// Deterministic, so it is the tree an evaluation of that layout traverses.
AnyWideTree wide_layout_tree(const Scene& scene, const Tree& tree, const Layout& layout, Executor& exec);
// The result's `layout` block for a wide tree made in `collapse_ms`.
Json wide_layout_json(const Layout& layout, const AnyWideTree& wide, float ct, float ci, double collapse_ms);

// `kept`, where given, receives the evaluation with every ray's counters (keep_counts).
void add_evaluation(Json& j, const Scene& scene, const Tree& tree, const EvalSpec& spec, unsigned threads, float ct,
                    float ci, EvalResult* kept = nullptr);

// The result JSON of `bvhlab eval` for a tree that fits `scene` (expect_tree_matches):
// `pipeline` as the result names it ("file:" + the tree file for the CLI), `tree` the
// value of config.tree. When the tree violates an invariant, the result says so (valid:
// false, violations) and holds no rays; else add_evaluation's blocks, `kept` as there.
struct EvalRun {
  Json result;
  std::vector<std::string> violations;
  // An evaluation's two failures (exit 1, RuntimeError in Python), one line each, for
  // every caller alike. `what` names the tree (its file, or what was built).
  void throw_if_invalid(const std::string& what) const;
  void throw_if_hits_disagree(const std::string& scene) const;
};
EvalRun eval_tree(const Scene& scene, const Tree& tree, const std::string& pipeline, const Json& tree_name,
                  const EvalSpec& spec, unsigned threads, float ct, float ci, EvalResult* kept = nullptr);

// `bvhlab builders --json` (bvhlab.builders/1): the registry's stages, the layout
// registry's layouts and the ray-set table (measure/registry_json.cpp).
Json builders_json();

std::vector<std::string> split_list(const std::string& s);

}  // namespace bvhlab
