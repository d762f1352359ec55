// Trees the tests build by hand, so that metrics and traversal are tested without the
// builders (which have their own tests).
#pragma once

#include <algorithm>
#include <initializer_list>
#include <cstdint>
#include <utility>
#include <string>
#include <vector>

#include "builders/builder.hpp"
#include "core/scene.hpp"
#include "core/tree.hpp"
#include "layouts/layout.hpp"
#include "traversal/rays.hpp"

namespace bvhlab::test {

inline Scene scene_of(std::vector<Triangle> tris) {
  Scene s;
  s.name = "test";
  s.triangles = std::move(tris);
  s.classify();
  return s;
}

inline std::vector<uint32_t> included_ids(const Scene& s) {
  std::vector<uint32_t> ids;
  for (uint32_t i = 0; i < s.triangle_count(); ++i)
    if (!s.is_excluded(i)) ids.push_back(i);
  return ids;
}

inline Aabb bounds_of(const Scene& s, const std::vector<uint32_t>& ids, uint32_t lo, uint32_t hi) {
  Aabb b;
  for (uint32_t k = lo; k < hi; ++k) b.extend(s.triangles[ids[k]].bounds());
  return b;
}

// Object median on the largest centroid axis, ties by index; children stored at
// first, first + 1.
inline void median_build(const Scene& s, std::vector<uint32_t>& ids, uint32_t lo, uint32_t hi, uint32_t node,
                         Tree& t, uint32_t max_leaf) {
  t.nodes[node].bounds = bounds_of(s, ids, lo, hi);
  if (hi - lo <= max_leaf) {
    t.nodes[node].first = lo;
    t.nodes[node].count = hi - lo;
    return;
  }
  Aabb cb;
  for (uint32_t k = lo; k < hi; ++k) cb.extend(s.triangles[ids[k]].centroid());
  const int axis = cb.largest_axis();
  const uint32_t mid = (lo + hi) / 2;
  std::nth_element(ids.begin() + lo, ids.begin() + mid, ids.begin() + hi, [&](uint32_t a, uint32_t b) {
    const float ca = s.triangles[a].centroid()[axis], cb2 = s.triangles[b].centroid()[axis];
    return ca < cb2 || (ca == cb2 && a < b);
  });
  const uint32_t first = uint32_t(t.nodes.size());
  t.nodes.resize(t.nodes.size() + 2);
  t.nodes[node].first = first;
  t.nodes[node].count = 0;
  median_build(s, ids, lo, mid, first, t, max_leaf);
  median_build(s, ids, mid, hi, first + 1, t, max_leaf);
}

inline Tree median_tree(const Scene& s, uint32_t max_leaf) {
  Tree t;
  std::vector<uint32_t> ids = included_ids(s);
  if (ids.empty()) return t;
  t.nodes.resize(1);
  median_build(s, ids, 0, uint32_t(ids.size()), 0, t, max_leaf);
  t.refs = ids;
  return t;
}

// The hand-made tree the core and metrics tests share.
// Four unit triangles along x: triangle i spans x in [2i, 2i+1].
inline Scene four_triangles() {
  Scene s;
  s.name = "hand:four";
  for (int i = 0; i < 4; ++i) {
    const float x = 2.f * i;
    s.triangles.push_back({{x, 0, 0}, {x + 1, 0, 0}, {x, 1, 0}});
  }
  s.classify();
  return s;
}

inline Aabb box_of(const Scene& s, std::initializer_list<uint32_t> ids) {
  Aabb b;
  for (uint32_t i : ids) b.extend(s.triangles[i].bounds());
  return b;
}

// root(0) -> 1 {0,1}, 2 -> 3 {2}, 4 {3}
inline Tree valid_tree(const Scene& s) {
  Tree t;
  t.nodes.resize(5);
  t.nodes[0] = {box_of(s, {0, 1, 2, 3}), 1, 0};
  t.nodes[1] = {box_of(s, {0, 1}), 0, 2};
  t.nodes[2] = {box_of(s, {2, 3}), 3, 0};
  t.nodes[3] = {box_of(s, {2}), 2, 1};
  t.nodes[4] = {box_of(s, {3}), 3, 1};
  t.refs = {0, 1, 2, 3};
  return t;
}

// A grid of n x n unit quads on z = 0, scaled by `scale` and moved by `offset`, each
// quad split along alternating diagonals.
inline Scene grid_scene(int n, float scale, Vec3 offset) {
  std::vector<Triangle> tris;
  auto p = [&](int i, int j) { return Vec3{float(i) * scale, float(j) * scale, 0.f} + offset; };
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      if ((i + j) % 2) {
        tris.push_back({p(i, j), p(i + 1, j), p(i + 1, j + 1)});
        tris.push_back({p(i, j), p(i + 1, j + 1), p(i, j + 1)});
      } else {
        tris.push_back({p(i, j), p(i + 1, j), p(i, j + 1)});
        tris.push_back({p(i + 1, j), p(i + 1, j + 1), p(i, j + 1)});
      }
    }
  return scene_of(tris);
}

// Small ray sets of every kind, for the loops over every builder and layout.
inline RaySetOptions small_rays() {
  RaySetOptions opt;
  opt.width = 24;
  opt.height = 16;
  opt.diffuse_per_hit = 1;
  opt.ao_per_hit = 1;
  opt.random_count = 256;
  return opt;
}

// The sanitizer suite (the asan preset: instrumented code runs 3-7x slower, and CI's
// time is the project's budget) samples the registry-wide cross products by one rule,
// docs/robustness.md "Under the sanitizers": where a loop over one registry (builders,
// passes, scenes) meets a second axis (scenes, qualities, thread counts, layouts), its
// i-th entry meets only the second axis's entry i mod n. A new builder, pass or layout
// then adds a constant number of cases there, never a product; the release run keeps
// every pair.
#ifdef BVHLAB_SANITIZED
inline constexpr bool kSanitized = true;
#else
inline constexpr bool kSanitized = false;
#endif

// Entry i of a loop meets these entries of `axis`: all of them in the release run, only
// axis[i mod n] under the sanitizers.
template <class T>
std::vector<T> sampled(const std::vector<T>& axis, size_t i) {
  if (!kSanitized || axis.empty()) return axis;
  return {axis[i % axis.size()]};
}

// Pre-splitting, a stage any builder takes (its common key presplit): ahead of a
// top-down and a bottom-up builder, a constant two pipelines whatever the registry
// holds, in every loop over the builders (every_builder_variant) and pipelines.
inline std::vector<std::string> presplit_pipelines() { return {"binned_sah:presplit=0.3", "ploc:presplit=0.3"}; }

// Every registered builder, then the pre-split ones.
inline std::vector<std::string> every_builder_variant() {
  std::vector<std::string> out = Registry::instance().builder_names();
  for (const std::string& p : presplit_pipelines()) out.push_back(p);
  return out;
}

// More keys on a builder's text: "binned_sah" + "max_leaf_size=1" -> "binned_sah:max_leaf_size=1",
// "binned_sah:presplit=0.3" + ... -> "binned_sah:presplit=0.3,max_leaf_size=1".
inline std::string with_keys(const std::string& builder, const std::string& keys) {
  if (keys.empty()) return builder;
  return builder + (builder.find(':') == std::string::npos ? ":" : ",") + keys;
}

// Every registered builder, and every builder followed by each pass that keeps the
// scene (a pass that moves the tree to another scene needs one): the loops over it check
// a new stage by its registration alone. Under the sanitizers (3-7x slower) the passes
// follow three builders, one of each kind of input a pass meets: a Morton tree (lbvh),
// a top-down SAH tree (binned_sah) and a spatial-split tree (sbvh); the release run
// keeps every pair (docs/robustness.md).
inline std::vector<std::string> every_pipeline() {
  std::vector<std::string> out;
  for (const std::string& b : Registry::instance().builder_names()) {
    out.push_back(b);
#ifdef BVHLAB_SANITIZED
    if (b != "lbvh" && b != "binned_sah" && b != "sbvh") continue;
#endif
    for (const RegistryEntry& e : Registry::instance().entries())
      if (e.is_pass() && !e.props.needs_target_scene) out.push_back(b + "+" + e.name);
  }
  for (const std::string& p : presplit_pipelines()) out.push_back(p);
  return out;
}

// Every layout variant the wide-tree tests check (tests/test_wide.cpp): each wide layout
// of the registry with its defaults, with each other value of each of its choice keys in
// turn ("bvh8:collapse=greedy", "bvh8:pack=1"), and with each key text it declares for
// the tests (LayoutProperties::test_variants). A new layout is checked by registering.
inline std::vector<std::string> every_layout_variant() {
  std::vector<std::string> out;
  for (const LayoutEntry& e : LayoutRegistry::instance().entries()) {
    if (e.width == 2) continue;  // bvh2 is the binary tree the wide ones are checked against
    out.push_back(e.name);
    for (const ParamInfo& p : e.params)
      if (p.type == ParamType::Choice &&
          std::find(e.props.shared_keys.begin(), e.props.shared_keys.end(), p.name) == e.props.shared_keys.end())
        for (const std::string& c : p.choices)
          if (c != p.default_text) out.push_back(e.name + ":" + p.name + "=" + c);
    for (const std::string& keys : e.props.test_variants) out.push_back(e.name + ":" + keys);
  }
  return out;
}

// The registry-wide wide-tree test on one scene: which layout variants go through the
// tree of which pipeline. A variant made from the scene alone (from_scene: Embree's
// own wide trees) is the same whatever the pipeline built: it goes through binned_sah's
// tree only. The others are a fixed sample that grows by a constant per new builder,
// pass or layout (docs/robustness.md): the three representative trees, lbvh, binned_sah
// and sbvh (a Morton, a top-down and a spatial-split tree), through every variant, and
// pipeline k through variant k mod V (a rotation over the V variants made from the
// tree), in release also through variant (k + V/2) mod V. Every kernel, scene and ray
// set either way.
struct WideCheck {
  std::string pipeline;
  std::vector<std::string> layouts;
};
inline std::vector<WideCheck> wide_checks() {
  std::vector<std::string> from_tree, from_scene;
  for (const std::string& v : every_layout_variant())
    (Layout::parse(v).entry->props.from_scene ? from_scene : from_tree).push_back(v);
  const std::vector<std::string> pipelines = every_pipeline();
  std::vector<WideCheck> out;
  for (size_t k = 0; k < pipelines.size(); ++k) {
    const std::string& p = pipelines[k];
    const bool representative = p == "lbvh" || p == "binned_sah" || p == "sbvh";
    // The pre-split pipelines are trees of a kind the others cover (spatial splits:
    // sbvh's): one variant each, by the rotation, in every build.
    const std::vector<std::string> ps = presplit_pipelines();
    const bool presplit = std::find(ps.begin(), ps.end(), p) != ps.end();
    // The others: one variant by the rotation under the sanitizers, two in release (the
    // layouts' code does not depend on the builder, and each builder's tree kind is one of
    // the representatives'), so a new builder or layout adds a constant, not a product.
    const size_t v = from_tree.size();
    std::vector<std::string> rotated{from_tree[k % v]};
    if (!kSanitized && !presplit && v > 1) rotated.push_back(from_tree[(k + v / 2) % v]);
    WideCheck c{p, representative ? from_tree : rotated};
    if (p == "binned_sah") c.layouts.insert(c.layouts.end(), from_scene.begin(), from_scene.end());
    out.push_back(std::move(c));
  }
  return out;
}

}  // namespace bvhlab::test
