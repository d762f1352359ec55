// The layout registry (docs/layouts.md): one table of every layout a tree can be traced
// in, beside the builders and passes of builders/builder.hpp. A layout is bvh2 (the
// binary tree as built and stored) or a 4- or 8-wide tree made in memory: a collapse
// of the binary tree (layouts/collapse.hpp: bvh4, bvh8) or another library's own wide
// tree of the scene (layouts/embree.cpp: embree4, embree8). Each entry has its name,
// width, parameters (described once, core/params.hpp), properties, a one-line summary
// and the function that makes its wide tree. A new layout joins by its file and its
// registration alone (BVHLAB_REGISTER_LAYOUT); Layout::parse, `bvhlab builders`, the
// measuring library and the wide-tree tests that iterate the registry then pick it up.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <utility>
#include <variant>
#include <vector>

#include <nlohmann/json.hpp>

#include "builders/builder.hpp"
#include "core/executor.hpp"
#include "core/params.hpp"
#include "core/scene.hpp"
#include "core/tree.hpp"
#include "core/wide_tree.hpp"

namespace bvhlab {

using AnyWideTree = std::variant<WideTree<4>, WideTree<8>>;

inline int width_of(const AnyWideTree& w) {
  return std::visit([](const auto& t) { return std::decay_t<decltype(t)>::kWidth; }, w);
}

// The wide tree of a configured layout for the binary tree `tree` of `scene`.
// Deterministic where the layout is not a reference: the same tree gives the same
// bytes at any thread count.
using LayoutMakeFn = std::function<AnyWideTree(const Tree& tree, const Scene& scene, Executor& exec)>;

// A layout with its keys read, ready to make wide trees.
struct ConfiguredLayout {
  uint32_t width = 2;
  std::string collapse = "none";  // how the wide tree is made (the result's layout.collapse): sah, greedy, embree
  LayoutMakeFn make;              // null for bvh2: the binary tree itself, traced as it is
};

struct LayoutProperties {
  // Another library's tree (Embree's): a yardstick, and not held to bvhlab's rule of
  // the same bytes at any thread count (its hits are held to the binary kernel's).
  bool reference = false;
  // Made from the scene alone, whatever tree the pipeline built (Embree's own wide
  // trees): the wide-tree tests check it once per scene, not once per pipeline.
  bool from_scene = false;
  // Key texts ("max_leaf_size=2") the wide-tree tests check besides the variants they
  // derive from the parameters (tests/test_trees.hpp, every_layout_variant).
  std::vector<std::string> test_variants;
  // Choice keys whose values only pick how another registered layout makes its tree
  // (bvh8q's collapse is bvh8's): the tests derive their variants there, not here, so
  // that the test matrix grows by a constant per layout.
  std::vector<std::string> shared_keys;
};

struct LayoutEntry {
  std::string name;
  uint32_t width = 2;             // 2 (the binary tree), 4 or 8
  std::string summary;            // one line: what the rays traverse
  std::vector<ParamInfo> params;  // every key
  // Reads the layout's keys (ParamReader::finish included) and returns the layout.
  std::function<ConfiguredLayout(ParamReader&)> configure;
  LayoutProperties props;
};

// An entry from a typed API: `params` describe the fields of Config, `make` builds the
// W-wide tree from a Config read from them (W = `width`), `collapse` says how, for the
// result's layout.collapse.
template <class Config>
LayoutEntry layout_entry(std::string name, uint32_t width, std::string summary, std::vector<Param<Config>> params,
                         std::function<AnyWideTree(const Tree&, const Scene&, const Config&, Executor&)> make,
                         std::function<std::string(const Config&)> collapse, LayoutProperties props = {}) {
  LayoutEntry e{std::move(name), width, std::move(summary), param_infos(params), nullptr, std::move(props)};
  e.configure = [params, width, make, collapse](ParamReader& r) -> ConfiguredLayout {
    const Config cfg = read_params(params, r);
    return {width, collapse(cfg),
            [cfg, make](const Tree& tree, const Scene& scene, Executor& exec) { return make(tree, scene, cfg, exec); }};
  };
  return e;
}

class LayoutRegistry {
 public:
  static LayoutRegistry& instance();
  void add(LayoutEntry e);
  const LayoutEntry* find(const std::string& name) const;
  const std::vector<LayoutEntry>& entries() const { return entries_; }  // by name
  std::vector<std::string> names() const;
  std::vector<std::string> wide_names() const;  // every layout but the binary tree
  // The `layouts` array of `bvhlab builders --json`: name, kind "layout", width,
  // summary, properties, params [{name, type, default, range, help}].
  nlohmann::ordered_json to_json() const;

 private:
  std::vector<LayoutEntry> entries_;
};

struct LayoutRegistrar {
  explicit LayoutRegistrar(LayoutEntry e) { LayoutRegistry::instance().add(std::move(e)); }
};

#define BVHLAB_REGISTER_LAYOUT(...) \
  static ::bvhlab::LayoutRegistrar BVHLAB_CONCAT(bvhlab_layout_registrar_, __LINE__) { __VA_ARGS__ }

// A parsed layout: `NAME[:k=v,...]`, read by the same parameter parser as the stages
// of a pipeline (core/params.hpp).
struct Layout {
  std::string name;  // bvh2, bvh4, bvh8, embree4, embree8, ...
  const LayoutEntry* entry = nullptr;
  ConfiguredLayout config;
  nlohmann::ordered_json resolved;  // {"name": "bvh4", "width": 4, "collapse": "sah", ...}: every key with its value

  // InputError naming the layout and key on anything unknown.
  static Layout parse(const std::string& text);
  std::string text() const;  // the canonical text, every key spelled out
  // The binary tree itself (bvh2): nothing to make, traced by the binary kernel.
  bool binary() const { return !config.make; }
  // The wide tree the rays traverse; InputError for bvh2.
  AnyWideTree make(const Tree& tree, const Scene& scene, Executor& exec) const;
};

}  // namespace bvhlab
