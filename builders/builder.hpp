// The builder registry: one table of every builder and pass, each a function plus a
// typed config parsed from `k=v` keys (SPEC section 3 PIPELINE). A new builder joins
// by registering itself (BVHLAB_REGISTER) in its own file; the CLI, the experiment
// runner and the tests that iterate the registry then pick it up with no other change.
#pragma once

#include <functional>
#include <map>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/executor.hpp"
#include "core/scene.hpp"
#include "core/tree.hpp"

namespace bvhlab {

// Parameters every builder takes (SPEC/issue 3). Passes inherit the builder's values,
// so a treelet pass collapses leaves with the same max_leaf_size and SAH constants.
struct CommonConfig {
  uint32_t max_leaf_size = 8;  // 1..255
  uint32_t min_leaf_size = 1;  // 1..max_leaf_size: never split below this count
  float ct = 1.f;              // SAH cost of an inner node (traversal step)
  float ci = 1.f;              // SAH cost of one triangle test
};

struct ParamSpec {
  std::string name;
  std::string default_value;
  std::string range;  // human-readable: "4..256", "object|spatial"
  std::string doc;
};

// Reads `k=v` parameters of one pipeline stage, validating each against its range
// and remembering the resolved value for the result JSON. `finish()` rejects any key
// that no one asked for, naming the valid ones.
class ParamReader {
 public:
  ParamReader(std::string stage, std::map<std::string, std::string> values, const std::vector<ParamSpec>& specs);

  uint32_t get_uint(const std::string& key, uint32_t def, uint32_t lo, uint32_t hi);
  float get_float(const std::string& key, float def, float lo, float hi);
  std::string get_choice(const std::string& key, const std::string& def, const std::vector<std::string>& choices);
  void finish();

  const nlohmann::ordered_json& resolved() const { return resolved_; }
  const std::string& stage() const { return stage_; }

 private:
  const std::string* take(const std::string& key);
  std::string stage_;
  std::map<std::string, std::string> values_;
  std::map<std::string, bool> used_;
  std::vector<std::string> valid_;
  nlohmann::ordered_json resolved_ = nlohmann::ordered_json::object();
};

CommonConfig parse_common(ParamReader& r);
std::vector<ParamSpec> common_param_specs();

// What one run of a stage took: its wall time, timed by the harness, and the parts that
// a stage times itself because they are someone else's work. Embree's stages report
// "embree_call" (rtcBuildBVH alone) apart from "prepare" and "convert" (ours), so that
// Embree is charged with its own call only.
inline constexpr const char* kEmbreeCallPart = "embree_call";
struct StageTime {
  double ms = 0.0;
  std::vector<std::pair<std::string, double>> parts;  // in the order the stage reported them
};

struct BuildContext {
  const Scene& scene;         // the scene the tree is for (for refit: the new one)
  const BuildInput& input;    // bounds and centroids of its included triangles
  const CommonConfig& common;
  Executor& exec;
  StageTime* time = nullptr;  // where a stage reports its parts; null when nobody asks

  void report_part(const char* name, double ms) const {
    if (time) time->parts.emplace_back(name, ms);
  }
};

// A configured stage, ready to run: builders fill an empty tree, passes rewrite one.
using StageFn = std::function<void(Tree&, const BuildContext&)>;

struct RegistryEntry {
  std::string name;
  bool is_pass = false;
  std::string summary;             // one line: method, paper, when to use
  std::vector<ParamSpec> params;   // stage-specific keys (common ones are added for builders)
  std::function<StageFn(ParamReader&)> configure;
  // A pass that moves the tree to another scene's vertices (refit): it runs only with a
  // target scene (build --refit-to, an experiment's "animation").
  bool needs_target_scene = false;
};

class Registry {
 public:
  static Registry& instance();
  void add(RegistryEntry e);
  const RegistryEntry* find(const std::string& name) const;
  const std::vector<RegistryEntry>& entries() const { return entries_; }
  std::vector<std::string> builder_names() const;
  std::vector<std::string> pass_names() const;

 private:
  std::vector<RegistryEntry> entries_;
};

struct Registrar {
  explicit Registrar(RegistryEntry e) { Registry::instance().add(std::move(e)); }
};

#define BVHLAB_CONCAT_INNER(a, b) a##b
#define BVHLAB_CONCAT(a, b) BVHLAB_CONCAT_INNER(a, b)
#define BVHLAB_REGISTER(...) static ::bvhlab::Registrar BVHLAB_CONCAT(bvhlab_registrar_, __LINE__){__VA_ARGS__}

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
  // Some stage needs a target scene (RegistryEntry::needs_target_scene).
  bool needs_target_scene() const;

 private:
  struct Stage {
    std::string name;
    StageFn fn;
    bool needs_target_scene = false;
  };
  std::string text_;
  CommonConfig common_;
  std::vector<Stage> stages_;
  nlohmann::ordered_json config_;
};

// Shared by builders: turns per-leaf local primitive indices (0..input.size()-1) into
// scene triangle ids in place.
void map_refs_to_ids(Tree& tree, const BuildInput& input);

}  // namespace bvhlab
