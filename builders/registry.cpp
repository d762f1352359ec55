#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <sstream>

#include "builders/builder.hpp"
#include "core/error.hpp"

namespace bvhlab {
namespace {

std::string join(const std::vector<std::string>& v, const std::string& sep = ", ") {
  std::string s;
  for (size_t i = 0; i < v.size(); ++i) s += (i ? sep : "") + v[i];
  return s;
}

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t");
  if (b == std::string::npos) return "";
  return s.substr(b, s.find_last_not_of(" \t") - b + 1);
}

}  // namespace

ParamReader::ParamReader(std::string stage, std::map<std::string, std::string> values, const std::vector<ParamSpec>& specs)
    : stage_(std::move(stage)), values_(std::move(values)) {
  for (const auto& s : specs) valid_.push_back(s.name);
}

const std::string* ParamReader::take(const std::string& key) {
  auto it = values_.find(key);
  if (it == values_.end()) return nullptr;
  used_[key] = true;
  return &it->second;
}

uint32_t ParamReader::get_uint(const std::string& key, uint32_t def, uint32_t lo, uint32_t hi) {
  uint32_t v = def;
  if (const std::string* s = take(key)) {
    char* end = nullptr;
    errno = 0;
    const long long x = std::strtoll(s->c_str(), &end, 10);
    if (s->empty() || *end != '\0' || errno != 0 || x < lo || x > hi)
      throw InputError(stage_ + ": " + key + "=" + *s + " is not valid; expected an integer in " + std::to_string(lo) +
                       ".." + std::to_string(hi));
    v = static_cast<uint32_t>(x);
  }
  resolved_[key] = v;
  return v;
}

float ParamReader::get_float(const std::string& key, float def, float lo, float hi) {
  float v = def;
  if (const std::string* s = take(key)) {
    char* end = nullptr;
    const double x = std::strtod(s->c_str(), &end);
    if (s->empty() || *end != '\0' || !std::isfinite(x) || x < lo || x > hi) {
      std::ostringstream os;
      os << stage_ << ": " << key << "=" << *s << " is not valid; expected a number in " << lo << ".." << hi;
      throw InputError(os.str());
    }
    v = static_cast<float>(x);
  }
  resolved_[key] = v;
  return v;
}

std::string ParamReader::get_choice(const std::string& key, const std::string& def, const std::vector<std::string>& choices) {
  std::string v = def;
  if (const std::string* s = take(key)) {
    if (std::find(choices.begin(), choices.end(), *s) == choices.end())
      throw InputError(stage_ + ": " + key + "=" + *s + " is not valid; expected one of " + join(choices, "|"));
    v = *s;
  }
  resolved_[key] = v;
  return v;
}

void ParamReader::finish() {
  for (const auto& [k, v] : values_)
    if (!used_.count(k))
      throw InputError(stage_ + ": unknown key '" + k + "'; valid keys: " + (valid_.empty() ? "(none)" : join(valid_)));
}

std::vector<ParamSpec> common_param_specs() {
  return {
      {"max_leaf_size", "8", "1..255", "largest leaf; SAH may stop earlier"},
      {"min_leaf_size", "1", "1..max_leaf_size", "never split a node with this many triangles or fewer"},
      {"ct", "1", "0..1e6", "SAH cost of traversing an inner node"},
      {"ci", "1", "1e-6..1e6", "SAH cost of one ray-triangle test"},
  };
}

CommonConfig parse_common(ParamReader& r) {
  CommonConfig c;
  c.max_leaf_size = r.get_uint("max_leaf_size", 8, 1, 255);
  c.min_leaf_size = r.get_uint("min_leaf_size", 1, 1, c.max_leaf_size);
  c.ct = r.get_float("ct", 1.f, 0.f, 1e6f);
  c.ci = r.get_float("ci", 1.f, 1e-6f, 1e6f);
  return c;
}

Registry& Registry::instance() {
  static Registry r;
  return r;
}

void Registry::add(RegistryEntry e) {
  BVHLAB_CHECK(find(e.name) == nullptr);
  if (!e.is_pass) {
    auto common = common_param_specs();
    e.params.insert(e.params.end(), common.begin(), common.end());
  }
  entries_.push_back(std::move(e));
  // Registration order depends on link order; keep listings stable and readable.
  std::stable_sort(entries_.begin(), entries_.end(), [](const RegistryEntry& a, const RegistryEntry& b) {
    if (a.is_pass != b.is_pass) return !a.is_pass;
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
    if (!e.is_pass) v.push_back(e.name);
  return v;
}

std::vector<std::string> Registry::pass_names() const {
  std::vector<std::string> v;
  for (const auto& e : entries_)
    if (e.is_pass) v.push_back(e.name);
  return v;
}

Pipeline Pipeline::parse(const std::string& text) {
  Pipeline p;
  p.text_ = text;
  const Registry& reg = Registry::instance();
  std::vector<std::string> parts;
  {
    std::string cur;
    for (char c : text) {
      if (c == '+') { parts.push_back(cur); cur.clear(); }
      else cur += c;
    }
    parts.push_back(cur);
  }
  p.config_ = nlohmann::ordered_json::object();
  nlohmann::ordered_json passes = nlohmann::ordered_json::array();
  for (size_t i = 0; i < parts.size(); ++i) {
    const std::string part = trim(parts[i]);
    const auto colon = part.find(':');
    const std::string name = trim(part.substr(0, colon));
    if (name.empty()) throw InputError("pipeline '" + text + "': empty stage; expected builder[:k=v,...][+pass[:k=v,...]]...");
    const RegistryEntry* e = reg.find(name);
    if (!e || e->is_pass != (i > 0)) {
      if (i == 0) {
        if (e) throw InputError("pipeline '" + text + "': '" + name + "' is a pass; a pipeline starts with a builder: " + join(reg.builder_names()));
        throw InputError("pipeline '" + text + "': unknown builder '" + name + "'; builders: " + join(reg.builder_names()));
      }
      if (e) throw InputError("pipeline '" + text + "': '" + name + "' is a builder; after '+' comes a pass: " + join(reg.pass_names()));
      throw InputError("pipeline '" + text + "': unknown pass '" + name + "'; passes: " + join(reg.pass_names()));
    }
    std::map<std::string, std::string> kv;
    if (colon != std::string::npos) {
      std::stringstream ss(part.substr(colon + 1));
      std::string item;
      while (std::getline(ss, item, ',')) {
        item = trim(item);
        const auto eq = item.find('=');
        if (item.empty() || eq == std::string::npos || eq == 0)
          throw InputError(name + ": parameter '" + item + "' is not of the form key=value");
        const std::string k = trim(item.substr(0, eq));
        if (kv.count(k)) throw InputError(name + ": key '" + k + "' given twice");
        kv[k] = trim(item.substr(eq + 1));
      }
    }
    ParamReader r(name, kv, e->params);
    if (i == 0) p.common_ = parse_common(r);
    StageFn fn = e->configure(r);
    r.finish();
    if (i == 0) {
      p.config_["builder"] = name;
      for (auto& [k, v] : r.resolved().items()) p.config_[k] = v;
    } else {
      nlohmann::ordered_json pc = nlohmann::ordered_json::object();
      pc["pass"] = name;
      for (auto& [k, v] : r.resolved().items()) pc[k] = v;
      passes.push_back(pc);
    }
    p.stages_.push_back({name, std::move(fn), e->needs_target_scene});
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
    exec.run([&] { stages_[i].fn(tree, ctx); });
    st.ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    if (stage_times) stage_times->push_back(std::move(st));
  }
  return tree;
}

void map_refs_to_ids(Tree& tree, const BuildInput& input) {
  for (uint32_t& r : tree.refs) r = input.ids[r];
}

}  // namespace bvhlab
