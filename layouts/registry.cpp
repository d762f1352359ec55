// The layout registry and the layout parser: see layout.hpp. bvh2, the binary tree
// itself, is registered here; the wide layouts in their own files.
#include <algorithm>

#include "core/error.hpp"
#include "core/strings.hpp"
#include "layouts/layout.hpp"

namespace bvhlab {
namespace {

BVHLAB_REGISTER_LAYOUT(LayoutEntry{"bvh2", 2, "the binary tree as built and stored (the tree file's layout)", {},
                                   [](ParamReader& r) {
                                     r.finish({});
                                     return ConfiguredLayout{};
                                   },
                                   {}});

}  // namespace

LayoutRegistry& LayoutRegistry::instance() {
  static LayoutRegistry r;
  return r;
}

void LayoutRegistry::add(LayoutEntry e) {
  BVHLAB_CHECK(find(e.name) == nullptr);
  BVHLAB_CHECK(e.width == 2 || e.width == 4 || e.width == 8);  // the widths of AnyWideTree
  entries_.push_back(std::move(e));
  // Registration order depends on link order; keep listings stable and readable.
  std::stable_sort(entries_.begin(), entries_.end(),
                   [](const LayoutEntry& a, const LayoutEntry& b) { return a.name < b.name; });
}

const LayoutEntry* LayoutRegistry::find(const std::string& name) const {
  for (const LayoutEntry& e : entries_)
    if (e.name == name) return &e;
  return nullptr;
}

std::vector<std::string> LayoutRegistry::names() const {
  std::vector<std::string> v;
  for (const LayoutEntry& e : entries_) v.push_back(e.name);
  return v;
}

std::vector<std::string> LayoutRegistry::wide_names() const {
  std::vector<std::string> v;
  for (const LayoutEntry& e : entries_)
    if (e.width != 2) v.push_back(e.name);
  return v;
}

nlohmann::ordered_json LayoutRegistry::to_json() const {
  nlohmann::ordered_json all = nlohmann::ordered_json::array();
  for (const LayoutEntry& e : entries_) {
    all.push_back({{"name", e.name},
                   {"kind", "layout"},
                   {"width", e.width},
                   {"summary", e.summary},
                   {"reference", e.props.reference},
                   {"from_scene", e.props.from_scene},
                   {"params", params_json(e.params)}});
  }
  return all;
}

Layout Layout::parse(const std::string& text) {
  const auto colon = text.find(':');
  const std::string name = colon == std::string::npos ? text : text.substr(0, colon);
  const LayoutRegistry& reg = LayoutRegistry::instance();
  const LayoutEntry* e = reg.find(name);
  if (!e) throw InputError("layout '" + text + "': unknown layout '" + name + "'; layouts: " + join(reg.names(), ", "));
  Layout l;
  l.name = name;
  l.entry = e;
  ParamReader r("layout " + name,
                colon == std::string::npos ? std::map<std::string, std::string>{}
                                           : split_key_values(text.substr(colon + 1), "layout " + name));
  l.config = e->configure(r);
  l.resolved = nlohmann::ordered_json{{"name", name}, {"width", e->width}};
  for (auto& [k, v] : r.resolved().items()) l.resolved[k] = v;
  return l;
}

std::string Layout::text() const {
  std::string s = name;
  const char* sep = ":";
  for (auto& [k, v] : resolved.items()) {
    if (k == "name" || k == "width") continue;
    s += sep + k + "=" + (v.is_string() ? v.get<std::string>() : format_number(v.get<double>()));
    sep = ",";
  }
  return s;
}

AnyWideTree Layout::make(const Tree& tree, const Scene& scene, Executor& exec) const {
  if (binary())
    throw InputError("layout " + name + ": the binary tree itself, not a wide layout (" +
                     join(LayoutRegistry::instance().wide_names(), ", ") + ")");
  AnyWideTree w = config.make(tree, scene, exec);
  BVHLAB_CHECK_EQ(uint32_t(width_of(w)), config.width);
  return w;
}

}  // namespace bvhlab
