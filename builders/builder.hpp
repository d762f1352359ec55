// The builder registry: one table of every builder and pass. Each has a typed C++ API
// of its own (builders/NAME.hpp: a Config and build_NAME(const BuildInput&, const
// Config&, Executor&), or a pass function), and a registry entry that wraps it: the
// Config's parameters described once (core/params.hpp), read from `k=v` keys of a
// pipeline (docs/cli.md, "Pipelines"), and the stage's properties (EntryProperties). A
// new builder or pass joins by its file and its registration alone (BVHLAB_REGISTER);
// the CLI, the experiment runner, advise, stress and the tests that iterate the
// registry then pick it up.
#pragma once

#include <functional>
#include <map>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/executor.hpp"
#include "core/params.hpp"
#include "core/scene.hpp"
#include "core/tree.hpp"

namespace bvhlab {

// The largest max_leaf_size of our builders (a leaf's count is a u32, but nothing is
// gained past this); Embree's is 32 (builders/embree.hpp).
inline constexpr uint32_t kMaxLeafSize = 255;

// Parameters every builder takes. Passes inherit the builder's values, so a treelet
// pass collapses leaves with the same max_leaf_size and SAH constants.
struct CommonConfig {
  uint32_t max_leaf_size = 8;  // largest leaf; SAH may stop earlier
  uint32_t min_leaf_size = 1;  // 1..max_leaf_size: never split below this count
  float ct = 1.f;              // SAH cost of an inner node (traversal step)
  float ci = 1.f;              // SAH cost of one triangle test
  // Pre-splitting before any builder (builders/presplit.hpp): at most this fraction of
  // the triangle count in extra references; 0 (the default): off.
  float presplit = 0.f;
};

// Their descriptions; `max_leaf_limit` is the builder's own bound on max_leaf_size.
std::vector<Param<CommonConfig>> common_params(uint32_t max_leaf_limit = kMaxLeafSize);

// What one run of a stage took: its wall time, timed by the harness, and the parts that
// a stage times itself because they are someone else's work. Embree's stages report
// "embree_call" (rtcBuildBVH alone) apart from "prepare" and "convert" (ours), so that
// Embree is charged with its own call only.
inline constexpr const char* kEmbreeCallPart = "embree_call";
struct StageTime {
  double ms = 0.0;
  std::vector<std::pair<std::string, double>> parts;  // in the order the stage reported them

  void report_part(const char* name, double part_ms) { parts.emplace_back(name, part_ms); }
};

struct BuildContext {
  const Scene& scene;         // the scene the tree is for (for refit: the new one)
  const BuildInput& input;    // bounds and centroids of its included triangles
  const CommonConfig& common;
  Executor& exec;
  StageTime* time = nullptr;  // where a stage reports its parts; null when nobody asks
};

// A configured stage, ready to run: builders fill an empty tree, passes rewrite one.
using StageFn = std::function<void(Tree&, const BuildContext&)>;

// Layouts (wide trees) are no stage of a pipeline: they have a registry of their own
// (layouts/layout.hpp), which the measuring library applies to the finished tree.
enum class StageKind { Builder, Pass };

struct ConfiguredStage {
  StageFn fn;
  CommonConfig common;  // builders: their common keys; passes inherit the builder's
};

// A stage's properties, as its registration gives them ({.slow = true}).
struct EntryProperties {
  // A pass that moves the tree to another scene's vertices (refit): it runs only with a
  // target scene (build --refit-to, an experiment's "animation").
  bool needs_target_scene = false;
  // Another library's builder (Embree's): a yardstick, and not held to bvhlab's rule of
  // the same tree bytes at any thread count.
  bool reference = false;
  // Seconds per build (a pass: per run) at 10^6 triangles: advise leaves such builders
  // out on big scenes unless asked, and the 10^6 determinism test runs each once.
  bool slow = false;
  // The baseline of time and SAH ratios in tables and charts (embree_medium).
  bool baseline = false;
};

struct RegistryEntry {
  std::string name;
  StageKind kind = StageKind::Builder;
  std::string summary;              // one line: method, paper, when to use
  std::vector<ParamInfo> params;    // every key, the common ones included (builders)
  // Reads the stage's keys (ParamReader::finish included) and returns the stage.
  std::function<ConfiguredStage(ParamReader&)> configure;
  EntryProperties props;

  bool is_pass() const { return kind == StageKind::Pass; }
};

// Any builder after pre-splitting (builders/presplit.hpp, the common key presplit):
// `build` runs on the context's input with large triangles cut into fragments, and
// the tree is marked as having spatial splits where any fragment was made. The split
// is reported as the stage's part "presplit".
Tree build_presplit(const BuildContext& ctx, float budget, const std::function<Tree(const BuildContext&)>& build);

// A builder's entry from its typed API: Config has a `CommonConfig common` member; its
// own parameters are `own`, the common ones are added (bounded by `max_leaf_limit`).
template <class Config>
RegistryEntry builder_entry(std::string name, std::string summary, std::vector<Param<Config>> own,
                            std::function<Tree(const BuildContext&, const Config&)> build, EntryProperties props = {},
                            uint32_t max_leaf_limit = kMaxLeafSize) {
  // Read common keys first (the order of the resolved config), print own keys first.
  std::vector<Param<Config>> read = nested_params(&Config::common, common_params(max_leaf_limit));
  read.insert(read.end(), own.begin(), own.end());
  std::vector<ParamInfo> shown = param_infos(own);
  for (const Param<CommonConfig>& p : common_params(max_leaf_limit)) shown.push_back(p.info);
  RegistryEntry e{std::move(name), StageKind::Builder, std::move(summary), std::move(shown), nullptr, props};
  e.configure = [read, build](ParamReader& r) -> ConfiguredStage {
    const Config cfg = read_params(read, r);
    return {[cfg, build](Tree& tree, const BuildContext& ctx) {
              if (cfg.common.presplit > 0.f) {
                tree = build_presplit(ctx, cfg.common.presplit, [&](const BuildContext& c) { return build(c, cfg); });
                return;
              }
              tree = build(ctx, cfg);
            },
            cfg.common};
  };
  return e;
}

// A pass's entry: `run` rewrites the tree in place with the context's common keys.
template <class Config>
RegistryEntry pass_entry(std::string name, std::string summary, std::vector<Param<Config>> params,
                         std::function<void(Tree&, const BuildContext&, const Config&)> run, EntryProperties props = {}) {
  RegistryEntry e{std::move(name), StageKind::Pass, std::move(summary), param_infos(params), nullptr, props};
  e.configure = [params, run](ParamReader& r) -> ConfiguredStage {
    const Config cfg = read_params(params, r);
    return {[cfg, run](Tree& tree, const BuildContext& ctx) { run(tree, ctx, cfg); }, {}};
  };
  return e;
}

class Registry {
 public:
  static Registry& instance();
  void add(RegistryEntry e);
  const RegistryEntry* find(const std::string& name) const;
  const std::vector<RegistryEntry>& entries() const { return entries_; }
  std::vector<std::string> builder_names() const;
  std::vector<std::string> pass_names() const;
  // Every entry as JSON (`bvhlab builders --json`): name, kind, summary, properties,
  // params [{name, type, default, range, help}].
  nlohmann::ordered_json to_json() const;

 private:
  std::vector<RegistryEntry> entries_;
};

struct Registrar {
  explicit Registrar(RegistryEntry e) { Registry::instance().add(std::move(e)); }
};

#define BVHLAB_CONCAT_INNER(a, b) a##b
#define BVHLAB_CONCAT(a, b) BVHLAB_CONCAT_INNER(a, b)
#define BVHLAB_REGISTER(...) static ::bvhlab::Registrar BVHLAB_CONCAT(bvhlab_registrar_, __LINE__){__VA_ARGS__}

// The stages of a pipeline's text, split at '+', each trimmed: "lbvh + treelet:size=5"
// gives "lbvh" and "treelet:size=5". The one splitter of pipeline text (Pipeline::parse,
// experiment sweeps).
std::vector<std::string> split_pipeline_stages(const std::string& text);
// One stage's name and its `k=v,...` text ("" when it has none).
std::pair<std::string, std::string> split_stage(const std::string& stage);

// A parsed PIPELINE: `builder[:k=v,...][+pass[:k=v,...]]...`.
class Pipeline {
 public:
  // Throws InputError naming the stage and key on any unknown name, key or value.
  static Pipeline parse(const std::string& text);

  // Builds the tree for `scene`. `refit_to`, when given, is the scene the refit pass
  // moves the tree to (same triangle count; it becomes the tree's scene from there on).
  // `stage_times`, when given, receives the wall time of each stage (builder first)
  // and the parts the stage reported.
  Tree run(const Scene& scene, const BuildInput& input, Executor& exec, const Scene* refit_to = nullptr,
           std::vector<StageTime>* stage_times = nullptr) const;
  std::vector<std::string> stage_names() const;

  const std::string& text() const { return text_; }
  const CommonConfig& common() const { return common_; }
  // {"builder": name, "max_leaf_size": 8, ..., "passes": [{"pass": "treelet", ...}]}
  const nlohmann::ordered_json& resolved_config() const { return config_; }
  // Some stage needs a target scene (EntryProperties::needs_target_scene).
  bool needs_target_scene() const;
  // The builder's registry entry.
  const RegistryEntry& builder() const { return *builder_; }

 private:
  struct Stage {
    std::string name;
    StageFn fn;
    bool needs_target_scene = false;
  };
  std::string text_;
  CommonConfig common_;
  const RegistryEntry* builder_ = nullptr;
  std::vector<Stage> stages_;
  nlohmann::ordered_json config_;
};

// Shared by builders: turns per-leaf local primitive indices (0..input.size()-1) into
// scene triangle ids in place.
void map_refs_to_ids(Tree& tree, const BuildInput& input);

// The entry that is the baseline of ratios (EntryProperties::baseline), or null.
const RegistryEntry* baseline_entry();

}  // namespace bvhlab
