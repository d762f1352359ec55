// The registry, the pipeline parser and the stage runner: see builder.hpp.
#include <algorithm>
#include <chrono>
#include <sstream>

#include "builders/builder.hpp"
#include "core/error.hpp"
#include "core/strings.hpp"

namespace bvhlab {
namespace {

// The entry named by one stage of `text`, or an InputError listing what is valid.
const RegistryEntry& stage_entry(const std::string& text, const std::string& name, bool first) {
  const Registry& reg = Registry::instance();
  if (name.empty()) throw InputError("pipeline '" + text + "': empty stage; expected builder[:k=v,...][+pass[:k=v,...]]...");
  const RegistryEntry* e = reg.find(name);
  if (e && e->is_pass() != first) return *e;
  if (first) {
    if (e) throw InputError("pipeline '" + text + "': '" + name + "' is a pass; a pipeline starts with a builder: " + join(reg.builder_names(), ", "));
    throw InputError("pipeline '" + text + "': unknown builder '" + name + "'; builders: " + join(reg.builder_names(), ", "));
  }
  if (e) throw InputError("pipeline '" + text + "': '" + name + "' is a builder; after '+' comes a pass: " + join(reg.pass_names(), ", "));
  throw InputError("pipeline '" + text + "': unknown pass '" + name + "'; passes: " + join(reg.pass_names(), ", "));
}

}  // namespace

std::vector<Param<CommonConfig>> common_params(uint32_t max_leaf_limit) {
  return {
      integer_param(&CommonConfig::max_leaf_size, "max_leaf_size", 1u, max_leaf_limit, "largest leaf; SAH may stop earlier"),
      integer_param(&CommonConfig::min_leaf_size, "min_leaf_size", 1u, max_leaf_limit,
                    "never split a node with this many triangles or fewer",
                    std::function<uint32_t(const CommonConfig&)>([](const CommonConfig& c) { return c.max_leaf_size; }),
                    "max_leaf_size"),
      number_param(&CommonConfig::ct, "ct", 0.f, 1e6f, "SAH cost of traversing an inner node"),
      number_param(&CommonConfig::ci, "ci", 1e-6f, 1e6f, "SAH cost of one ray-triangle test"),
      number_param(&CommonConfig::presplit, "presplit", 0.f, 1.f,
                   "pre-split large triangles before the build (Karras & Aila 2013): at most this fraction of the "
                   "triangle count in extra fragments; 0: off"),
  };
}

Registry& Registry::instance() {
  static Registry r;
  return r;
}

void Registry::add(RegistryEntry e) {
  BVHLAB_CHECK(find(e.name) == nullptr);
  entries_.push_back(std::move(e));
  // Registration order depends on link order; keep listings stable and readable.
  std::stable_sort(entries_.begin(), entries_.end(), [](const RegistryEntry& a, const RegistryEntry& b) {
    if (a.is_pass() != b.is_pass()) return !a.is_pass();
    return a.name < b.name;
  });
}

const RegistryEntry* Registry::find(const std::string& name) const {
  for (const auto& e : entries_)
    if (e.name == name) return &e;
  return nullptr;
}

std::vector<std::string> Registry::builder_names() const {
  std::vector<std::string> v;
  for (const auto& e : entries_)
    if (!e.is_pass()) v.push_back(e.name);
  return v;
}

std::vector<std::string> Registry::pass_names() const {
  std::vector<std::string> v;
  for (const auto& e : entries_)
    if (e.is_pass()) v.push_back(e.name);
  return v;
}

nlohmann::ordered_json Registry::to_json() const {
  nlohmann::ordered_json all = nlohmann::ordered_json::array();
  for (const RegistryEntry& e : entries_) {
    all.push_back({{"name", e.name},
                   {"kind", e.is_pass() ? "pass" : "builder"},
                   {"summary", e.summary},
                   {"needs_target_scene", e.props.needs_target_scene},
                   {"reference", e.props.reference},
                   {"slow", e.props.slow},
                   {"baseline", e.props.baseline},
                   {"params", params_json(e.params)}});
  }
  return {{"schema", "bvhlab.builders/1"}, {"stages", all}};
}

const RegistryEntry* baseline_entry() {
  for (const RegistryEntry& e : Registry::instance().entries())
    if (e.props.baseline) return &e;
  return nullptr;
}

std::vector<std::string> split_pipeline_stages(const std::string& text) {
  std::vector<std::string> parts;
  std::string cur;
  for (char c : text) {
    if (c == '+') {
      parts.push_back(trim(cur));
      cur.clear();
    } else {
      cur += c;
    }
  }
  parts.push_back(trim(cur));
  return parts;
}

std::pair<std::string, std::string> split_stage(const std::string& stage) {
  const auto colon = stage.find(':');
  if (colon == std::string::npos) return {trim(stage), ""};
  return {trim(stage.substr(0, colon)), stage.substr(colon + 1)};
}

Pipeline Pipeline::parse(const std::string& text) {
  Pipeline p;
  p.text_ = text;
  // One rule for a pipeline's text wherever it comes from (the CLI, experiment files,
  // Python): no spaces, no ':' without parameters after it (docs/cli.md).
  if (text.find_first_of(" \t\r\n\v\f") != std::string::npos)
    throw InputError("pipeline '" + text + "': spaces are not allowed; expected builder[:k=v,...][+pass[:k=v,...]]...");
  const std::vector<std::string> parts = split_pipeline_stages(text);
  for (const std::string& part : parts)
    if (!part.empty() && part.back() == ':')
      throw InputError("pipeline '" + text + "': '" + part + "' has no parameters after its ':'");
  p.config_ = nlohmann::ordered_json::object();
  nlohmann::ordered_json passes = nlohmann::ordered_json::array();
  for (size_t i = 0; i < parts.size(); ++i) {
    const auto [name, params] = split_stage(parts[i]);
    const RegistryEntry& e = stage_entry(text, name, i == 0);
    ParamReader r(name, params.empty() && parts[i].find(':') == std::string::npos
                            ? std::map<std::string, std::string>{}
                            : split_key_values(params, name));
    ConfiguredStage st = e.configure(r);
    nlohmann::ordered_json resolved = nlohmann::ordered_json::object();
    resolved[i == 0 ? "builder" : "pass"] = name;
    for (auto& [k, v] : r.resolved().items()) resolved[k] = v;
    if (i == 0) {
      p.common_ = st.common;
      p.builder_ = &e;
      p.config_ = resolved;
    } else {
      passes.push_back(resolved);
    }
    p.stages_.push_back({name, std::move(st.fn), e.props.needs_target_scene});
  }
  p.config_["passes"] = passes;
  return p;
}

bool Pipeline::needs_target_scene() const {
  for (const Stage& st : stages_)
    if (st.needs_target_scene) return true;
  return false;
}

std::vector<std::string> Pipeline::stage_names() const {
  std::vector<std::string> v;
  for (const Stage& st : stages_) v.push_back(st.name);
  return v;
}

Tree Pipeline::run(const Scene& scene, const BuildInput& input, Executor& exec, const Scene* refit_to,
                   std::vector<StageTime>* stage_times) const {
  if (stage_times) stage_times->clear();
  Tree tree;
  BuildInput refit_input;
  const Scene* cur = &scene;
  const BuildInput* cur_in = &input;
  for (size_t i = 0; i < stages_.size(); ++i) {
    if (stages_[i].needs_target_scene) {
      if (!refit_to)
        throw InputError("pipeline '" + text_ + "': the " + stages_[i].name + " pass needs a target scene (--refit-to SCENE2)");
      if (refit_to->triangle_count() != scene.triangle_count())
        throw InputError("refit: target scene " + refit_to->name + " has " + std::to_string(refit_to->triangle_count()) +
                         " triangles, the tree's scene " + std::to_string(scene.triangle_count()));
      if (refit_to->excluded != scene.excluded)
        throw InputError("refit: target scene " + refit_to->name + " excludes other triangles than " + scene.name +
                         " (non-finite vertices moved); rebuild instead");
      refit_input = make_build_input(*refit_to);
      cur = refit_to;
      cur_in = &refit_input;
    }
    StageTime st;
    BuildContext ctx{*cur, *cur_in, common_, exec, stage_times ? &st : nullptr};
    const auto t0 = std::chrono::steady_clock::now();
    try {
      exec.run([&] { stages_[i].fn(tree, ctx); });
    } catch (const std::bad_alloc&) {
      throw OutOfMemory("out of memory in stage " + stages_[i].name + " of " + text_ + " on " + cur->name + " (" +
                        std::to_string(cur_in->size()) + " triangles)");
    } catch (const OutOfMemory& e) {
      throw OutOfMemory("out of memory in stage " + stages_[i].name + " of " + text_ + " on " + cur->name + " (" +
                        std::to_string(cur_in->size()) + " triangles): " + e.what());
    }
    st.ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    if (stage_times) stage_times->push_back(std::move(st));
  }
  return tree;
}

void map_refs_to_ids(Tree& tree, const BuildInput& input) {
  for (uint32_t& r : tree.refs) r = input.ids[r];
}

}  // namespace bvhlab
