// traversal/: the watertight triangle test on an edge-hitting corpus at several
// scales, the robust box test on zero direction components, closest-hit and any-hit
// traversal against brute force on hand-made scenes and trees (and on every
// registered builder over the shared scenes), counter consistency, ray sets, the
// Embree native scene and evaluate(), the primary cameras, and the rays Embree refuses.
#include <catch2/catch.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <cstring>
#include <iostream>
#include <numeric>
#include <thread>
#include <sstream>

#include "builders/builder.hpp"
#include "core/error.hpp"
#include "core/executor.hpp"
#include "core/npy.hpp"
#include "core/scene.hpp"
#include "core/tree.hpp"
#include "datasets/scenes.hpp"
#include "layouts/collapse.hpp"
#include "traversal/embree_scene.hpp"
#include "traversal/eval.hpp"
#include "traversal/intersect.hpp"
#include "traversal/ray_file.hpp"
#include "traversal/rays.hpp"
#include "traversal/reference.hpp"
#include "traversal/traverse.hpp"
#include "traversal/traverse_wide.hpp"
#include "cli_helpers.hpp"
#include "measure/measure.hpp"
#include "measure/report.hpp"
#include "test_trees.hpp"

// Each test file's names live in a namespace of their own, so that the files can be
// compiled together (tests/CMakeLists.txt: a unity build).
namespace test_traversal_cases {

using namespace bvhlab;
using bvhlab::test::bounds_of;
using bvhlab::test::grid_scene;
using bvhlab::test::included_ids;
using bvhlab::test::median_tree;
using bvhlab::test::scene_of;
using bvhlab::test::CmdResult;
using bvhlab::test::run_cmd;
using bvhlab::test::scratch_dir;
using bvhlab::test::slurp;

namespace {

constexpr float kInf = std::numeric_limits<float>::infinity();

// Evaluation on 2 threads with one Embree build, as the small-scene cases run it;
// each case sets its own ray counts.
EvalOptions eval_options(uint32_t timing_repeats) {
  EvalOptions opt;
  opt.threads = 2;
  opt.timing_repeats = timing_repeats;
  opt.embree_build_runs = 1;
  return opt;
}

Tree one_leaf_tree(const Scene& s) {
  Tree t;
  t.refs = included_ids(s);
  if (t.refs.empty()) return t;
  Node n;
  n.bounds = s.bounds();
  n.first = 0;
  n.count = uint32_t(t.refs.size());
  t.nodes.push_back(n);
  return t;
}

// A chain: every inner node has one single-triangle leaf and the rest; depth n - 1.
// Deeper than the inline traversal stack, so the heap stack path runs.
Tree chain_tree(const Scene& s) {
  Tree t;
  t.refs = included_ids(s);
  const uint32_t n = uint32_t(t.refs.size());
  t.nodes.resize(1);
  uint32_t node = 0;
  for (uint32_t k = 0; k < n; ++k) {
    t.nodes[node].bounds = bounds_of(s, t.refs, k, n);
    if (k + 1 == n) {
      t.nodes[node].first = k;
      t.nodes[node].count = 1;
      break;
    }
    const uint32_t first = uint32_t(t.nodes.size());
    t.nodes.resize(first + 2);
    t.nodes[node].first = first;
    t.nodes[node].count = 0;
    t.nodes[first].bounds = s.triangles[t.refs[k]].bounds();
    t.nodes[first].first = k;
    t.nodes[first].count = 1;
    node = first + 1;
  }
  return t;
}

struct Lcg {
  uint64_t x;
  float next() {
    x = x * 6364136223846793005ull + 1442695040888963407ull;
    return float(x >> 40) * 0x1p-24f;
  }
};

Scene random_scene(uint32_t n, uint64_t seed, float size) {
  Lcg r{seed};
  std::vector<Triangle> tris;
  for (uint32_t i = 0; i < n; ++i) {
    const Vec3 c{r.next(), r.next(), r.next()};
    auto v = [&] { return c + Vec3{(r.next() - 0.5f) * size, (r.next() - 0.5f) * size, (r.next() - 0.5f) * size}; };
    tris.push_back({v(), v(), v()});
  }
  return scene_of(tris);
}

// Rays through and around the scene box: random origins in a box twice as large,
// random directions, some axis-parallel (zero direction components), some aimed at
// triangle vertices and centroids.
std::vector<Ray> test_rays(const Scene& s, uint32_t n, uint64_t seed) {
  Lcg r{seed};
  const Aabb b = s.bounds();
  const Vec3 c = b.center(), e = b.extent() + Vec3(1e-3f);
  const std::vector<uint32_t> ids = included_ids(s);
  std::vector<Ray> rays;
  for (uint32_t i = 0; i < n; ++i) {
    Ray ray;
    ray.org = c + Vec3{(r.next() - 0.5f) * 2 * e.x, (r.next() - 0.5f) * 2 * e.y, (r.next() - 0.5f) * 2 * e.z};
    const int kind = i % 4;
    if (kind == 0) {
      ray.dir = Vec3{r.next() - 0.5f, r.next() - 0.5f, r.next() - 0.5f};
    } else if (kind == 1) {
      Vec3 d(0.f);
      d[int(i / 4 % 3)] = (i / 12) % 2 ? 1.f : -1.f;
      ray.dir = d;
    } else {
      const Triangle& t = s.triangles[ids[size_t(r.next() * 0.999f * float(ids.size()))]];
      const Vec3 target = kind == 2 ? t.v0 : (t.v0 + t.v1 + t.v2) * (1.f / 3.f);
      ray.dir = target - ray.org;
    }
    if (ray.dir == Vec3(0.f)) ray.dir = Vec3{0, 0, 1};
    rays.push_back(ray);
  }
  return rays;
}

void require_same_as_brute_force(const Scene& s, const Tree& t, const std::vector<Ray>& rays) {
  const Traverser trav(t, s);
  for (size_t i = 0; i < rays.size(); ++i) {
    const Hit ref = brute_force_one(s, rays[i], Query::ClosestHit);
    const Hit ours = trav.closest_hit(rays[i]);
    INFO("ray " << i);
    REQUIRE(ours.tri == ref.tri);
    if (ref.hit()) {
      REQUIRE(std::memcmp(&ours.t, &ref.t, 4) == 0);
      REQUIRE(ours.u == ref.u);
      REQUIRE(ours.v == ref.v);
    }
    REQUIRE(trav.any_hit(rays[i]).hit() == ref.hit());
  }
}

}  // namespace

TEST_CASE("watertight triangle test: basic hit, barycentrics, both faces, t range", "[traversal]") {
  const Triangle tri{{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  Ray r;
  r.org = {0.25f, 0.5f, 2.f};
  r.dir = {0, 0, -1};
  float t, u, v;
  REQUIRE(intersect_triangle(RayPrecomp(r), tri, r.tmax, t, u, v));
  CHECK(t == 2.f);
  CHECK(u == 0.25f);  // weight of v1 = x
  CHECK(v == 0.5f);   // weight of v2 = y
  // From below (back face) too, with a non-unit direction: t scales.
  r.org = {0.25f, 0.5f, -2.f};
  r.dir = {0, 0, 4};
  REQUIRE(intersect_triangle(RayPrecomp(r), tri, r.tmax, t, u, v));
  CHECK(t == 0.5f);
  // Outside the t range, and pointing away.
  CHECK_FALSE(intersect_triangle(RayPrecomp(r), tri, 0.4f, t, u, v));
  r.dir = {0, 0, -1};
  CHECK_FALSE(intersect_triangle(RayPrecomp(r), tri, kInf, t, u, v));
  // Outside the triangle.
  r.org = {0.75f, 0.5f, 1.f};
  CHECK_FALSE(intersect_triangle(RayPrecomp(r), tri, kInf, t, u, v));
  // Degenerate triangle and a ray in the triangle's plane: no hit, no NaN.
  const Triangle deg{{0, 0, 0}, {1, 1, 1}, {2, 2, 2}};
  r.org = {-1, -1, -1};
  r.dir = {1, 1, 1};
  CHECK_FALSE(intersect_triangle(RayPrecomp(r), deg, kInf, t, u, v));
  r.org = {-1, 0.25f, 0};
  r.dir = {1, 0, 0};
  CHECK_FALSE(intersect_triangle(RayPrecomp(r), tri, kInf, t, u, v));
}

TEST_CASE("triangles at every scale hit with the right t (no absolute epsilon)", "[traversal]") {
  // tinybvh's |det| < 1e-6 cutoff lost small ones (measured when tinybvh was run on these meshes).
  // Beyond 1e12 float products overflow (U * Az ~ scale^3) and below 1e-13 they
  // underflow: the double fallback must give the right, finite t there too.
  for (float scale : {1e-30f, 1e-13f, 1e-6f, 1e-4f, 1e-2f, 1.f, 1e2f, 1e4f, 1e6f, 1e13f, 1e18f, 1e30f}) {
    const Triangle tri{{0, 0, 0}, {scale, 0, 0}, {0, scale, 0}};
    Ray r;
    r.org = {0.25f * scale, 0.25f * scale, 3.f * scale};
    r.dir = {0.01f, -0.02f, -1.f};
    float t = 0, u, v;
    INFO("scale " << scale);
    CHECK(intersect_triangle(RayPrecomp(r), tri, kInf, t, u, v));
    CHECK(t == Approx(3.f * scale).epsilon(1e-6));
    CHECK(u == Approx(0.28f).epsilon(1e-5));  // x = 0.25 + 0.03 at z = 0
    CHECK(v == Approx(0.19f).epsilon(1e-5));  // y = 0.25 - 0.06
  }
}

TEST_CASE("box test: zero direction components, rays in slab planes, grazing rays", "[traversal]") {
  const Aabb box{{0, 0, 0}, {1, 1, 1}};
  float tn;
  auto hit = [&](Vec3 o, Vec3 d) {
    Ray r;
    r.org = o;
    r.dir = d;
    return intersect_box(RayPrecomp(r), box, kInf, tn);
  };
  CHECK(hit({0.5f, 0.5f, -1}, {0, 0, 1}));
  CHECK(tn == 1.f);
  CHECK(hit({0.5f, 0.5f, 2}, {0, 0, -1}));
  CHECK(hit({0.5f, 0.5f, 2}, {-0.f, -0.f, -1}));  // negative zeros
  CHECK_FALSE(hit({1.5f, 0.5f, -1}, {0, 0, 1}));
  CHECK_FALSE(hit({-0.5f, 0.5f, -1}, {-0.f, 0, 1}));
  // In the plane of a face, parallel to it: 0 * inf = NaN must not lose the box.
  CHECK(hit({0, 0.5f, -1}, {0, 0, 1}));
  CHECK(hit({1, 0.5f, -1}, {0, 0, 1}));
  CHECK(hit({1, 0.5f, -1}, {-0.f, 0, 1}));
  CHECK(hit({0, 0, -1}, {0, 0, 1}));  // along an edge
  CHECK(hit({1, 1, 5}, {0, 0, -1}));
  // Grazing a corner diagonally, and a flat box.
  CHECK(hit({-1, -1, 0.5f}, {1, 1, 0}));
  const Aabb flat{{0, 0, 0}, {1, 1, 0}};
  Ray r;
  r.org = {0.5f, 0.5f, 1};
  r.dir = {0, 0, -1};
  CHECK(intersect_box(RayPrecomp(r), flat, kInf, tn));
  r.org = {-1, 0.5f, 0};
  r.dir = {1, 0, 0};
  CHECK(intersect_box(RayPrecomp(r), flat, kInf, tn));
  // Behind the origin and beyond tmax: miss.
  r.org = {0.5f, 0.5f, 2};
  r.dir = {0, 0, 1};
  CHECK_FALSE(intersect_box(RayPrecomp(r), box, kInf, tn));
  r.dir = {0, 0, -1};
  CHECK_FALSE(intersect_box(RayPrecomp(r), box, 0.5f, tn));
  CHECK(intersect_box(RayPrecomp(r), box, 1.f, tn));  // touching at t = tmax counts
}

TEST_CASE("edge-hitting corpus: rays through shared grid edges and vertices never miss", "[traversal]") {
  // Rays parallel to z and diagonal ones aimed exactly at interior grid vertices and
  // edge midpoints (exactly representable: quarter steps of a power-of-two grid),
  // on grids at several scales and offsets. The union of the triangles is the full
  // square, so every ray through its interior must hit; watertightness promises it
  // whatever rounding does, also when the target is not exact (scale 0.1, 1e4 + offset).
  const int n = 8;
  const std::vector<std::pair<float, Vec3>> frames{
      {1.f, {0, 0, 0}},          {0x1p-10f, {0, 0, 0}},         {0x1p10f, {0, 0, 0}},
      {0.1f, {0, 0, 0}},         {1.f, {1000.f, -1000.f, 3.f}}, {1e-3f, {0.5f, 0.25f, -7.f}},
      {1e4f, {1e5f, 1e5f, 1e5f}}};
  const std::vector<Vec3> dirs{{0, 0, -1}, {0, 0, 1}, {0.25f, 0.25f, -1}, {-0.5f, 0.125f, -1}, {1, 1, -1},
                               {0.3f, -0.7f, -0.2f}};
  for (const auto& [scale, offset] : frames) {
    const Scene s = grid_scene(n, scale, offset);
    const Tree t = median_tree(s, 2);
    REQUIRE(check_tree(t, s).empty());
    const Traverser trav(t, s);
    uint64_t rays = 0, misses = 0, bf_misses = 0;
    for (int j = 1; j < 4 * n; ++j)
      for (int i = 1; i < 4 * n; ++i) {
        // Quarter steps: vertices (i, j multiples of 4), edge midpoints and quad interiors.
        const Vec3 target = Vec3{float(i) * 0.25f * scale, float(j) * 0.25f * scale, 0.f} + offset;
        for (Vec3 d : dirs) {
          Ray r;
          r.dir = d * scale;
          r.org = target - r.dir * 3.f;
          ++rays;
          misses += !trav.closest_hit(r).hit();
          misses += !trav.any_hit(r).hit();
          bf_misses += !brute_force_one(s, r, Query::ClosestHit).hit();
        }
      }
    INFO("scale " << scale << " offset " << offset.x);
    CHECK(rays == uint64_t(4 * n - 1) * (4 * n - 1) * dirs.size());
    CHECK(misses == 0);
    CHECK(bf_misses == 0);
  }
}

TEST_CASE("edge-hitting corpus: a fan of triangles around a vertex", "[traversal]") {
  // 16 triangles around the center, not axis-aligned and not exactly representable;
  // rays aimed at the shared center and at each spoke's points must hit.
  std::vector<Triangle> tris;
  const int k = 16;
  const Vec3 c{0.3f, -0.2f, 0.1f};
  auto rim = [&](int i) {
    const double a = 2 * 3.14159265358979 * i / k;
    return c + Vec3{float(std::cos(a)), float(std::sin(a)), float(0.3 * std::sin(3 * a))};
  };
  for (int i = 0; i < k; ++i) tris.push_back({c, rim(i), rim(i + 1)});
  const Scene s = scene_of(tris);
  const Tree t = median_tree(s, 1);
  const Traverser trav(t, s);
  Lcg rng{5};
  uint64_t misses = 0;
  for (int m = 0; m < 2000; ++m) {
    const int i = m % k;
    const float f = rng.next();
    const Vec3 target = m % 2 ? c : c + (rim(i) - c) * f;  // the center or a point on a spoke
    Ray r;
    r.dir = Vec3{rng.next() - 0.5f, rng.next() - 0.5f, -1.f};
    r.org = target - r.dir * 2.f;
    misses += !trav.closest_hit(r).hit();
    misses += !brute_force_one(s, r, Query::ClosestHit).hit();
  }
  CHECK(misses == 0);
}

TEST_CASE("closest hit and any hit equal brute force on hand-made scenes and trees", "[traversal]") {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  std::vector<std::pair<std::string, Scene>> scenes;
  scenes.emplace_back("random", random_scene(800, 1, 0.1f));
  scenes.emplace_back("random large tris", random_scene(200, 2, 0.8f));
  scenes.emplace_back("grid", grid_scene(12, 1.f, {0, 0, 0}));
  {
    // Duplicates (equal t: the smaller index must win), zero-area ones, an excluded one.
    Scene s = random_scene(100, 3, 0.2f);
    for (int i = 0; i < 50; ++i) s.triangles.push_back(s.triangles[i]);
    s.triangles.push_back({{0.5f, 0.5f, 0.5f}, {0.5f, 0.5f, 0.5f}, {0.5f, 0.5f, 0.5f}});
    s.triangles.push_back({{0, 0, 0}, {1, 1, 1}, {2, 2, 2}});
    s.triangles.push_back({{nan, 0, 0}, {1, 0, 0}, {0, 1, 0}});
    s.classify();
    scenes.emplace_back("duplicates", std::move(s));
  }
  for (const auto& [name, s] : scenes) {
    const std::vector<Ray> rays = test_rays(s, 1500, 7);
    SECTION(name + " median leaf 4") { require_same_as_brute_force(s, median_tree(s, 4), rays); }
    SECTION(name + " median leaf 1") { require_same_as_brute_force(s, median_tree(s, 1), rays); }
    SECTION(name + " one leaf") { require_same_as_brute_force(s, one_leaf_tree(s), rays); }
  }
}

TEST_CASE("a tree deeper than the inline stack, and a spatial-split tree", "[traversal]") {
  const Scene s = random_scene(300, 9, 0.2f);
  const std::vector<Ray> rays = test_rays(s, 800, 3);
  const Tree chain = chain_tree(s);
  REQUIRE(check_tree(chain, s).empty());
  REQUIRE(Traverser(chain, s).max_depth() == 299);
  require_same_as_brute_force(s, chain, rays);

  // Spatial splits: every triangle referenced by a second leaf too, as if split.
  Tree t = median_tree(s, 4);
  t.spatial_splits = true;
  Tree dup = t;
  const uint32_t r0 = uint32_t(t.refs.size());
  for (Node& n : dup.nodes)
    if (n.is_leaf()) {
      // Append the leaf's refs again plus one foreign triangle; the box grows to hold it.
      const uint32_t first = uint32_t(dup.refs.size());
      for (uint32_t k = n.first; k < n.first + n.count; ++k) dup.refs.push_back(dup.refs[k]);
      dup.refs.push_back(t.refs[(n.first + n.count) % r0]);
      n.bounds.extend(s.triangles[dup.refs.back()].bounds());
      n.first = first;
      n.count = uint32_t(dup.refs.size()) - first;
    }
  // Refit the inner boxes bottom-up (children have larger indices).
  for (size_t i = dup.nodes.size(); i-- > 0;)
    if (!dup.nodes[i].is_leaf()) dup.nodes[i].bounds = merge(dup.nodes[dup.nodes[i].first].bounds, dup.nodes[dup.nodes[i].first + 1].bounds);
  require_same_as_brute_force(s, dup, rays);
}

TEST_CASE("batched kernels equal single rays; counters are consistent", "[traversal]") {
  const Scene s = random_scene(500, 4, 0.1f);
  const std::vector<Ray> rays = test_rays(s, 2000, 11);
  const Tree t = median_tree(s, 4);
  const Traverser trav(t, s);
  Executor exec(2);
  for (Query q : {Query::ClosestHit, Query::AnyHit}) {
    std::vector<Hit> a(rays.size()), b(rays.size()), c(rays.size());
    std::vector<RayCounters> cnt(rays.size());
    trav.trace(rays, q, a);
    trav.trace_parallel(rays, q, b, exec);
    trav.trace_counted(rays, q, c, cnt, exec);
    for (size_t i = 0; i < rays.size(); ++i) {
      const Hit one = q == Query::AnyHit ? trav.any_hit(rays[i]) : trav.closest_hit(rays[i]);
      REQUIRE(a[i].tri == one.tri);
      REQUIRE(b[i].tri == one.tri);
      REQUIRE(c[i].tri == one.tri);
      REQUIRE(cnt[i].node_tests >= 1);
      if (one.hit()) REQUIRE(cnt[i].tri_tests >= 1);
      RayCounters single;
      if (q == Query::AnyHit) trav.any_hit(rays[i], single);
      else trav.closest_hit(rays[i], single);
      REQUIRE(single.node_tests == cnt[i].node_tests);
      REQUIRE(single.tri_tests == cnt[i].tri_tests);
      REQUIRE(single.leaf_visits == cnt[i].leaf_visits);
      REQUIRE(cnt[i].leaf_visits <= cnt[i].tri_tests);
      REQUIRE(cnt[i].leaf_visits <= cnt[i].node_visits + 1);
      // node_tests = 1 (root) + 2 per inner node visited: always odd.
      REQUIRE(cnt[i].node_tests % 2 == 1);
    }
  }

  // One leaf: every ray that enters the root box tests every triangle (closest hit),
  // and makes exactly one box test.
  const Tree leaf = one_leaf_tree(s);
  const Traverser lt(leaf, s);
  uint64_t entered = 0;
  for (const Ray& r : rays) {
    RayCounters c;
    lt.closest_hit(r, c);
    CHECK(c.node_tests == 1);
    float tn;
    const bool in_box = intersect_box(RayPrecomp(r), leaf.nodes[0].bounds, r.tmax, tn);
    entered += in_box;
    CHECK(c.tri_tests == (in_box ? s.triangle_count() : 0u));
    CHECK(c.leaf_visits == (in_box ? 1u : 0u));
  }
  CHECK(entered > rays.size() / 4);
}

TEST_CASE("leaf count variability: a two-leaf tree whose leaves per ray are known by hand, binary and wide", "[traversal][lcv]") {
  // A: the lower-left half of the unit square at z = 0; B: the upper-right half at z = 2.
  const Scene s = scene_of({Triangle{{0, 0, 0}, {1, 0, 0}, {0, 1, 0}}, Triangle{{1, 0, 2}, {1, 1, 2}, {0, 1, 2}}});
  Tree t;
  t.refs = {0, 1};
  t.nodes.resize(3);
  t.nodes[0].bounds = s.bounds();
  t.nodes[0].first = 1;
  t.nodes[0].count = 0;
  for (uint32_t k = 0; k < 2; ++k) {
    t.nodes[1 + k].bounds = s.triangles[k].bounds();
    t.nodes[1 + k].first = k;
    t.nodes[1 + k].count = 1;
  }
  REQUIRE(check_tree(t, s).empty());
  auto ray = [](Vec3 o, Vec3 d) {
    Ray r;
    r.org = o;
    r.dir = d;
    return r;
  };
  const std::vector<Ray> rays = {
      ray({0.2f, 0.2f, -1}, {0, 0, 1}),  // hits A; B's box starts past the hit: 1 leaf
      ray({0.9f, 0.9f, -1}, {0, 0, 1}),  // in A's box, off A, then hits B: 2 leaves
      ray({5, 5, -1}, {0, 0, 1}),        // misses the root's children: 0
      ray({0.2f, 0.2f, 3}, {0, 0, -1}),  // from above: B's box, off B, then A: 2
  };
  const std::vector<uint32_t> want = {1, 2, 0, 2};
  Executor exec(1);
  std::vector<Hit> hits(rays.size());
  std::vector<RayCounters> c(rays.size());
  Traverser(t, s).trace_counted(rays, Query::ClosestHit, hits, c, exec);
  for (size_t i = 0; i < rays.size(); ++i) CHECK(c[i].leaf_visits == want[i]);
  CHECK(hits[0].tri == 0);
  CHECK(hits[1].tri == 1);
  CHECK_FALSE(hits[2].hit());
  CHECK(hits[3].tri == 0);
  CollapseConfig greedy;
  greedy.collapse = Collapse::Greedy;
  const WideTree<4> w = collapse_wide<4>(t, greedy);
  for (Kernel k : available_kernels(4)) {
    INFO(to_string(k));
    std::vector<RayCounters> cw(rays.size());
    WideTraverser<4>(w, s, k).trace_counted(rays, Query::ClosestHit, hits, cw, exec);
    for (size_t i = 0; i < rays.size(); ++i) CHECK(cw[i].leaf_visits == want[i]);
  }
  // LCV is the population standard deviation of those counts: mean 5/4, variance 11/16.
  std::vector<uint32_t> v(want);
  const CountSummary sum = summarize_counts(v);
  CHECK(sum.mean == 1.25);
  CHECK(sum.stddev == Approx(std::sqrt(11.0 / 16.0)).epsilon(1e-12));
  CHECK(sum.max == 2);
  CHECK(summarize_counts({3, 3, 3}).stddev == 0.0);
}

TEST_CASE("empty tree and empty ray batches", "[traversal]") {
  const Scene s;
  const Tree t;
  const Traverser trav(t, s);
  Ray r;
  r.dir = {0, 0, 1};
  CHECK_FALSE(trav.closest_hit(r).hit());
  CHECK(trav.closest_hit(r).t == kInf);
  CHECK_FALSE(trav.any_hit(r).hit());
  Executor exec(1);
  std::vector<Ray> none;
  std::vector<Hit> hits;
  std::vector<RayCounters> cnt;
  trav.trace(none, Query::ClosestHit, hits);
  trav.trace_parallel(none, Query::AnyHit, hits, exec);
  trav.trace_counted(none, Query::ClosestHit, hits, cnt, exec);
}

TEST_CASE("ray sets: sizes, determinism, validity, empty scene", "[traversal]") {
  const Scene s = grid_scene(16, 0.1f, {0, 0, 0});
  RaySetOptions opt;
  opt.width = 32;
  opt.height = 24;
  opt.diffuse_per_hit = 3;
  opt.ao_per_hit = 2;
  const auto sets = make_ray_sets(s, ray_set_names(), opt);
  REQUIRE(sets.size() == 5);
  CHECK(sets[0].name == "primary");
  CHECK(sets[0].rays.size() == 32 * 24);
  CHECK(sets[4].rays.size() == 32 * 24);  // random: width*height by default
  CHECK(sets[1].query == Query::AnyHit);
  CHECK(sets[3].query == Query::AnyHit);
  CHECK(sets[2].query == Query::ClosestHit);
  // The camera sees the whole grid plane: a fair share of primary rays hit it.
  const Tree t = median_tree(s, 4);
  const Traverser trav(t, s);
  uint64_t hits = 0;
  for (const Ray& r : sets[0].rays) hits += trav.closest_hit(r).hit();
  CHECK(hits > 50);
  CHECK(sets[1].rays.size() == hits);      // one shadow ray per primary hit
  CHECK(sets[2].rays.size() == 3 * hits);  // diffuse
  CHECK(sets[3].rays.size() == 2 * hits);  // ao
  for (const RaySet& set : sets)
    for (const Ray& r : set.rays) {
      REQUIRE(embree_accepts(r));
      REQUIRE(length(r.dir) == Approx(1.f).epsilon(1e-5));
    }
  // A shadow ray to a light above an open plane is never occluded, and the offset
  // keeps diffuse rays from re-hitting their own surface.
  for (const Ray& r : sets[1].rays) CHECK_FALSE(trav.any_hit(r).hit());
  uint64_t self = 0;
  for (const Ray& r : sets[2].rays) self += trav.closest_hit(r).hit();
  CHECK(self == 0);

  // Same seed, same rays, bit for bit; another seed, other random rays.
  const auto again = make_ray_sets(s, {"diffuse", "random"}, opt);
  REQUIRE(again[0].rays.size() == sets[2].rays.size());
  CHECK(std::memcmp(again[0].rays.data(), sets[2].rays.data(), sets[2].rays.size() * sizeof(Ray)) == 0);
  CHECK(std::memcmp(again[1].rays.data(), sets[4].rays.data(), sets[4].rays.size() * sizeof(Ray)) == 0);
  opt.seed += 1;
  const auto other = make_ray_sets(s, {"random"}, opt);
  CHECK(std::memcmp(other[0].rays.data(), sets[4].rays.data(), sets[4].rays.size() * sizeof(Ray)) != 0);

  // Empty scene: every set has zero rays.
  for (const RaySet& set : make_ray_sets(Scene{}, ray_set_names(), opt)) CHECK(set.rays.empty());
  CHECK_THROWS_AS(make_ray_sets(s, {"primary", "bogus"}, opt), InputError);
}

TEST_CASE("Embree native scene agrees with brute force and maps ids past excluded triangles", "[traversal]") {
  Scene s = random_scene(400, 21, 0.1f);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  s.triangles.insert(s.triangles.begin() + 10, Triangle{{nan, 0, 0}, {1, 0, 0}, {0, 1, 0}});
  s.classify();
  REQUIRE(s.excluded == std::vector<uint32_t>{10});
  const EmbreeScene es(s, EmbreeQuality::Medium);
  CHECK(es.build_ms() >= 0.0);
  // Without the rays aimed exactly at (unshared) triangle corners: on such measure-zero
  // boundaries our closed test and Embree's legitimately differ.
  std::vector<Ray> rays;
  {
    const std::vector<Ray> all = test_rays(s, 2000, 5);
    for (size_t i = 0; i < all.size(); ++i)
      if (i % 4 != 2) rays.push_back(all[i]);
  }
  Executor exec(2);
  std::vector<Hit> ours(rays.size()), emb(rays.size()), emb_any(rays.size());
  const double ms1 = es.trace(rays, Query::ClosestHit, emb);
  const double ms2 = es.trace_parallel(rays, Query::AnyHit, emb_any, exec);
  CHECK(ms1 >= 0.0);
  CHECK(ms2 >= 0.0);
  for (size_t i = 0; i < rays.size(); ++i) {
    ours[i] = brute_force_one(s, rays[i], Query::ClosestHit);
    CHECK(emb[i].tri != 10);
    CHECK(emb_any[i].hit() == emb[i].hit());
  }
  const Agreement a = compare_hits(ours, emb, Query::ClosestHit, "embree");
  for (size_t k = 0; k < std::min<size_t>(5, a.disagreements.size()); ++k) {
    const auto& d = a.disagreements[k];
    WARN("ray " << d.ray << " ours " << d.ours.tri << " t " << d.ours.t << " embree " << d.reference.tri << " t " << d.reference.t);
  }
  // Different triangle tests: only rays through shared edges may differ, and this
  // soup has none that matter.
  CHECK(a.fraction >= 0.995);
  CHECK(a.disagreements.size() == a.rays - a.agreeing);
  CHECK(es.rejected() == 0);
  // A ray Embree would assert on is refused, not passed on.
  Ray bad;
  bad.dir = {0, 0, 1};
  bad.tmin = 2.f;
  bad.tmax = 1.f;
  CHECK_FALSE(es.closest_hit(bad).hit());
  bad.tmin = 0.f;
  bad.org.x = nan;
  CHECK_FALSE(es.any_hit(bad).hit());
  CHECK(es.rejected() == 2);

  const EmbreeScene empty(Scene{});
  Ray r;
  r.dir = {1, 0, 0};
  CHECK_FALSE(empty.closest_hit(r).hit());
}

TEST_CASE("agreement is by triangle: t differences are reported, every other difference listed", "[traversal]") {
  std::vector<Hit> a(5), b(5);
  a[0] = {1, 2.f, 0, 0};
  b[0] = {1, 2.f, 0, 0};  // identical
  a[1] = {1, 2.f, 0, 0};
  b[1] = {1, 2.1f, 0, 0};  // the same triangle, t 5 % apart: agreement, t difference reported
  a[2] = {1, 2.f, 0, 0};
  b[2] = {2, 2.f, 0, 0};  // triangle differs
  a[3] = {3, 1.f, 0, 0};  // hit vs miss
  const Agreement c = compare_hits(a, b, Query::ClosestHit, "brute_force");
  CHECK(c.rays == 5);
  CHECK(c.agreeing == 3);
  CHECK(c.fraction == 0.6);
  CHECK(c.max_t_rel_diff == Approx((2.1 - 2.0) / 2.1).epsilon(1e-6));
  REQUIRE(c.disagreements.size() == 2);
  CHECK(c.disagreements[0].ray == 2);
  CHECK(c.disagreements[1].ray == 3);
  CHECK(c.disagreements[0].verdict == Verdict::unjudged);
  // Any-hit compares hit/miss only.
  const Agreement d = compare_hits(a, b, Query::AnyHit, "embree");
  CHECK(d.agreeing == 4);
  CHECK(compare_hits({}, {}, Query::ClosestHit, "embree").fraction == 1.0);
}

TEST_CASE("float rounding: edge grazes and coincident surfaces, nothing a traversal bug gives", "[traversal]") {
  const Hit inside{7, 10.f, 0.3f, 0.3f}, edge{7, 10.f, 0.6f, 0.39999f}, vertex{7, 10.f, 0.f, 0.f}, miss{};
  const Hit farther{9, 12.f, 0.3f, 0.3f}, just_behind{9, 10.00005f, 0.3f, 0.3f};
  // Our false hit on an edge (1 - u - v = 1e-5) or a vertex: rounding; inside: not.
  CHECK(within_float_rounding(edge, miss, true, true));
  CHECK(within_float_rounding(vertex, miss, true, false));
  CHECK_FALSE(within_float_rounding(inside, miss, true, true));
  // The right answer grazes an edge we missed or hit past: rounding.
  CHECK(within_float_rounding(miss, edge, false, true));
  CHECK(within_float_rounding(farther, edge, false, true));
  // A farther triangle named where the closest is hit inside: a traversal bug's mark.
  CHECK_FALSE(within_float_rounding(farther, inside, false, true));
  CHECK_FALSE(within_float_rounding(miss, inside, false, true));
  // Two surfaces 5e-6 apart (relative): rounding; 20 % apart: not. Only the right
  // reference's t counts.
  CHECK(within_float_rounding(just_behind, inside, false, true));
  CHECK_FALSE(within_float_rounding(just_behind, inside, false, false));
  CHECK(kRoundingTieRel < 1e-4);
  // Embree's any-hit answer names no triangle: no edge to judge.
  CHECK_FALSE(within_float_rounding(miss, Hit{kHitUnknownTriangle, 1.f, 0.f, 0.f}, false, true));
}

TEST_CASE("the exact arbiter settles each disagreement: ours right, reference right, exact tie, neither, on a surface, float rounding", "[traversal]") {
  // Triangles 0 and 1 coincide at z = 1; triangle 2 lies behind them at z = 2, and
  // triangle 3 a float step behind them (coincident within rounding).
  const Triangle near{{-1, -1, 1}, {1, -1, 1}, {0, 1, 1}}, far{{-1, -1, 2}, {1, -1, 2}, {0, 1, 2}};
  const float z3 = 1.000001f;
  const Triangle close_behind{{-1, -1, z3}, {1, -1, z3}, {0, 1, z3}};
  const Scene s = test::scene_of({near, near, far, close_behind});
  const float inf = std::numeric_limits<float>::infinity();
  const Ray through{{0, 0, 0}, {0, 0, 1}, 0.f, inf}, aside{{5, 5, 0}, {0, 0, 1}, 0.f, inf}, on{{0, 0, 1}, {0, 0, 1}, 0.f, inf};
  // Just outside and just inside the edge y = -1 of every triangle (barycentric v -5e-6, 5e-6).
  const Ray past_edge{{0, -1.00001f, 0}, {0, 0, 1}, 0.f, inf}, inside_edge{{0, -0.99999f, 0}, {0, 0, 1}, 0.f, inf};
  // The barycentrics of (0, 0) in each triangle: u = 0.25, v = 0.5.
  const Hit h0{0, 1.f, 0.25f, 0.5f}, h1{1, 1.f, 0.25f, 0.5f}, h2{2, 2.f, 0.25f, 0.5f}, h3{3, z3, 0.25f, 0.5f}, miss{};
  const Hit grazed{0, 1.f, 0.5f, 0.f}, inside_graze{0, 1.f, 0.5f, 5e-6f};
  struct Case {
    Ray ray;
    Hit ours, ref;
    Verdict verdict;
  };
  const std::vector<Case> cases = {
      {through, h0, h1, Verdict::exact_tie},         // the copy: both right
      {through, h1, h0, Verdict::exact_tie},         // whichever index each picked
      {through, h2, h0, Verdict::reference_right},   // ours is behind the closest
      {through, h0, h2, Verdict::ours_right},
      {through, miss, h0, Verdict::reference_right},
      {through, h0, miss, Verdict::ours_right},
      {aside, h0, h1, Verdict::neither},             // nothing is hit there
      {aside, miss, h1, Verdict::ours_right},
      {on, h2, h0, Verdict::starts_on_surface},      // the exact closest hit is at t = tmin = 0
      {through, h3, h0, Verdict::float_rounding},    // a surface a float step behind the closest
      {past_edge, grazed, miss, Verdict::float_rounding},       // our false hit grazes the edge
      {inside_edge, miss, inside_graze, Verdict::float_rounding},  // we missed a graze
  };
  std::vector<Ray> rays;
  std::vector<Hit> ours, ref;
  for (const Case& c : cases) {
    rays.push_back(c.ray);
    ours.push_back(c.ours);
    ref.push_back(c.ref);
  }
  const Tree median = test::median_tree(s, 1);
  for (const Tree* filter : {static_cast<const Tree*>(nullptr), &median}) {
    Agreement a = compare_hits(ours, ref, Query::ClosestHit, "embree");
    REQUIRE(a.disagreements.size() == cases.size());
    arbitrate(a, s, rays, Query::ClosestHit, filter);
    CHECK(a.arbiter.arbitrated == cases.size());
    CHECK(a.arbiter.exact_tie == 2);
    CHECK(a.ties == 2);
    CHECK(a.arbiter.ours_right == 3);
    CHECK(a.arbiter.reference_right == 2);
    CHECK(a.arbiter.neither == 1);
    CHECK(a.arbiter.starts_on_surface == 1);
    CHECK(a.arbiter.float_rounding == 3);
    CHECK(a.arbiter.bvhlab_wrong() == 3);
    CHECK(a.agreeing == 2);  // the ties
    REQUIRE(a.disagreements.size() == cases.size() - 2);
    for (const Disagreement& d : a.disagreements) {
      INFO("ray " << d.ray);
      CHECK(d.verdict == cases[d.ray].verdict);
    }
  }
  // Any-hit: Embree's occlusion names no triangle.
  Agreement any = compare_hits(std::vector<Hit>{miss, miss, h2}, std::vector<Hit>{Hit{kHitUnknownTriangle, 0, 0, 0}, Hit{kHitUnknownTriangle, 0, 0, 0}, miss},
                               Query::AnyHit, "embree");
  arbitrate(any, s, std::vector<Ray>{through, aside, through}, Query::AnyHit, nullptr);
  REQUIRE(any.disagreements.size() == 3);
  CHECK(any.disagreements[0].verdict == Verdict::reference_right);
  CHECK(any.disagreements[1].verdict == Verdict::ours_right);
  CHECK(any.disagreements[2].verdict == Verdict::ours_right);  // the far triangle is hit: a right any-hit answer
  // The cap: only that many are judged, spread over the list.
  Agreement capped = compare_hits(ours, ref, Query::ClosestHit, "embree");
  arbitrate(capped, s, rays, Query::ClosestHit, nullptr, 3);
  CHECK(capped.arbiter.arbitrated == 3);
  CHECK(std::count_if(capped.disagreements.begin(), capped.disagreements.end(),
                      [](const Disagreement& d) { return d.verdict == Verdict::unjudged; }) == long(cases.size() - 3));
}

TEST_CASE("a correct tree agrees fully with Embree on a scene whose every triangle has a twin", "[traversal]") {
  // Above the brute-force limit, so Embree is the reference; each twin is hit at the
  // same t as the original, and Embree may name either. Random triangles share no
  // edges, so the twins are the only ambiguity.
  Scene s = load_scene("proc:random:n=12000", true);
  REQUIRE(2 * s.triangle_count() > kBruteForceMaxTriangles);
  const size_t n = s.triangles.size();
  for (size_t i = 0; i < n; ++i) s.triangles.push_back(s.triangles[i]);
  s.classify();
  Executor exec(2);
  const Tree t = Pipeline::parse("binned_sah").run(s, make_build_input(s), exec);
  EvalOptions o;
  o.rays.width = o.rays.height = 128;
  o.embree_native = false;
  o.timing_repeats = 1;
  const EvalResult r = evaluate(s, t, {"primary", "diffuse"}, o);
  uint64_t ties = 0;
  for (const RaySetEval& e : r.rays) {
    INFO(e.name);
    CHECK(e.reference_kind == "embree");
    CHECK(e.agree_with_reference == 1.0);
    CHECK(e.disagreements.empty());
    ties += e.ties;
  }
  CHECK(ties > 0);  // Embree named the other twin somewhere, and it was judged a tie
}

TEST_CASE("evaluate: every field on a small scene, and an empty scene", "[traversal]") {
  const Scene s = random_scene(2000, 8, 0.05f);
  const Tree t = median_tree(s, 4);
  EvalOptions opt = eval_options(2);
  opt.rays.width = 48;
  opt.rays.height = 32;
  const EvalResult r = evaluate(s, t, ray_set_names(), opt);
  REQUIRE(r.rays.size() == 5);
  CHECK(r.threads == 2);
  for (const RaySetEval& e : r.rays) {
    INFO(e.name);
    CHECK(e.reference_kind == "brute_force");
    CHECK(e.agree_with_reference == 1.0);
    CHECK(e.disagreements.empty());
    CHECK(e.count > 0);
    CHECK(e.hits <= e.count);
    CHECK(e.node_tests.mean >= 1.0);
    CHECK(e.node_tests.p99 >= e.node_tests.mean * 0.5);
    CHECK(e.node_tests.max >= e.node_tests.p99);
    CHECK(e.mrays_per_s > 0.0);
    CHECK(e.mrays_per_s_all_threads > 0.0);
    CHECK(e.time_ms == e.time_single.median_ms);
  }
  CHECK(r.rays[0].count == 48 * 32);
  REQUIRE(r.embree_native.size() == 1);
  CHECK(r.embree_native[0].quality == "medium");
  REQUIRE(r.embree_native[0].rays.size() == 5);
  for (size_t k = 0; k < 5; ++k) {
    CHECK(r.embree_native[0].rays[k].count == r.rays[k].count);
    // Any-hit sets: hit/miss must match exactly for a correct tree up to edge cases.
    CHECK(double(r.embree_native[0].rays[k].hits) == Approx(double(r.rays[k].hits)).epsilon(0.01));
  }

  // Large-scene path: force the Embree reference.
  opt.brute_force_max = 100;
  opt.embree_native = false;
  const EvalResult re = evaluate(s, t, {"primary", "ao"}, opt);
  CHECK(re.rays[0].reference_kind == "embree");
  CHECK(re.rays[0].agree_with_reference >= 0.99);
  CHECK(re.rays[1].agree_with_reference >= 0.99);
  CHECK(re.embree_native.empty());

  const EvalResult empty = evaluate(Scene{}, Tree{}, ray_set_names(), opt);
  REQUIRE(empty.rays.size() == 5);
  for (const RaySetEval& e : empty.rays) {
    CHECK(e.count == 0);
    CHECK(e.agree_with_reference == 1.0);
    CHECK(e.mrays_per_s == 0.0);
  }
  CHECK_THROWS_AS(evaluate(s, t, {"primary", "primary"}, opt), InputError);
  CHECK_THROWS_AS(evaluate(s, t, {"nope"}, opt), InputError);
}

TEST_CASE("every registered builder, alone and with each pass: traversal equals brute force on the shared scenes",
          "[traversal][builders]") {
  const std::vector<std::string> builders = bvhlab::test::every_pipeline();
  std::vector<std::string> scenes = default_scenes();
  for (const char* p : {"proc:grid:n=4", "proc:single", "proc:identical:n=50", "proc:degenerate:n=300",
                        "proc:teapot_in_stadium:n=10"})
    scenes.push_back(p);
  Executor exec(2);
  const RaySetOptions opt = bvhlab::test::small_rays();
  for (const std::string& name : scenes) {
    INFO(name);
    const Scene s = load_scene(name, true);  // a scene that fails to load fails the test
    const BuildInput in = make_build_input(s);
    const auto sets = make_ray_sets(s, ray_set_names(), opt);
    // The answers depend on the scene and rays alone: brute force once, not per pipeline.
    std::vector<std::vector<Hit>> truth;
    for (const RaySet& set : sets) truth.push_back(brute_force(s, set.rays, set.query, exec));
    for (size_t i = 0; i < builders.size(); ++i) {
      const std::string& b = builders[i];
      // Under the sanitizers pipeline i meets scene i mod n only (test_trees.hpp's rule),
      // but a Morton, a top-down and a spatial-split tree meet every scene.
      const bool representative = b == "lbvh" || b == "binned_sah" || b == "sbvh";
      if (bvhlab::test::kSanitized && !representative && i % scenes.size() != size_t(&name - scenes.data()))
        continue;
      INFO(name << " / " << b);
      const Tree t = Pipeline::parse(b).run(s, in, exec);
      REQUIRE(check_tree(t, s).empty());
      const Traverser trav(t, s);
      for (size_t k = 0; k < sets.size(); ++k) {
        const RaySet& set = sets[k];
        std::vector<Hit> hits(set.rays.size());
        std::vector<RayCounters> cnt(set.rays.size());
        trav.trace_counted(set.rays, set.query, hits, cnt, exec);
        const Agreement a = compare_hits(hits, truth[k], set.query, "brute_force");
        INFO(set.name << ": " << a.disagreements.size() << " disagreements");
        CHECK(a.fraction == 1.0);
      }
    }
  }
}

TEST_CASE("evaluate on the robustness corpus: brute force agrees on every ray, at every scale", "[traversal]") {
  // Pathological scenes and scales (tiny, huge, far from the origin; 1e18 puts the
  // camera past what Embree accepts, so those rays must be refused, not passed on).
  EvalOptions opt = eval_options(1);
  opt.rays.width = 24;
  opt.rays.height = 16;
  opt.rays.diffuse_per_hit = 2;
  opt.rays.ao_per_hit = 2;
  opt.rays.random_count = 300;
  for (const char* name : {"proc:sphere:n=2", "proc:sphere:n=2@scale=1e-6", "proc:sphere:n=2@scale=1e6",
                           "proc:sphere:n=2@translate=1e6", "proc:sphere:n=2@scale=1e18", "proc:coincident:n=200",
                           "proc:identical:n=64", "proc:degenerate:n=200", "proc:teapot_in_stadium:n=8",
                           "proc:grid:n=3", "proc:single", "proc:empty"}) {
    INFO(name);
    const Scene s = load_scene(name, true);  // a scene that fails to load fails the test
    const Tree t = median_tree(s, 3);
    const EvalResult r = evaluate(s, t, ray_set_names(), opt);
    REQUIRE(r.rays.size() == 5);
    if (std::string(name).find("1e18") == std::string::npos) CHECK(r.embree_rejected_rays == 0);
    for (const RaySetEval& e : r.rays) {
      INFO(name << " / " << e.name << ": " << e.disagreements.size() << " disagreements of " << e.count);
      CHECK(e.reference_kind == "brute_force");
      CHECK(e.agree_with_reference == 1.0);
      for (size_t k = 0; k < std::min<size_t>(3, e.disagreements.size()); ++k) {
        const Disagreement& d = e.disagreements[k];
        WARN(name << " " << e.name << " ray " << d.ray << " ours " << d.ours.tri << " t=" << d.ours.t << " ref " << d.reference.tri << " t=" << d.reference.t);
      }
    }
  }
}

namespace {

// FNV-1a of the rays' bytes (Ray is 8 floats, no padding): a bit-for-bit fingerprint.
uint64_t rays_hash(const std::vector<Ray>& rays) {
  static_assert(sizeof(Ray) == 8 * sizeof(float));
  std::string bytes(rays.size() * sizeof(Ray), '\0');
  std::memcpy(bytes.data(), rays.data(), bytes.size());
  return fnv1a64(bytes);
}

struct Window {
  double x0, x1, y0, y1;
};

// Where the box's corners and the rays land on the camera's unit image plane, computed
// here from the camera's basis, independently of make_camera.
Window corner_window(const Camera& c, const Aabb& b) {
  Window w{1e300, -1e300, 1e300, -1e300};
  for (int k = 0; k < 8; ++k) {
    const Vec3 p{k & 1 ? b.max.x : b.min.x, k & 2 ? b.max.y : b.min.y, k & 4 ? b.max.z : b.min.z};
    const double dx = double(p.x) - c.eye.x, dy = double(p.y) - c.eye.y, dz = double(p.z) - c.eye.z;
    const double z = dx * c.forward.x + dy * c.forward.y + dz * c.forward.z;
    REQUIRE(z > 0.0);
    const double x = (dx * c.right.x + dy * c.right.y + dz * c.right.z) / z;
    const double y = (dx * c.up.x + dy * c.up.y + dz * c.up.z) / z;
    w = {std::min(w.x0, x), std::max(w.x1, x), std::min(w.y0, y), std::max(w.y1, y)};
  }
  return w;
}

Window ray_window(const Camera& c, const std::vector<Ray>& rays) {
  Window w{1e300, -1e300, 1e300, -1e300};
  for (const Ray& r : rays) {
    const double z = double(r.dir.x) * c.forward.x + double(r.dir.y) * c.forward.y + double(r.dir.z) * c.forward.z;
    const double x = (double(r.dir.x) * c.right.x + double(r.dir.y) * c.right.y + double(r.dir.z) * c.right.z) / z;
    const double y = (double(r.dir.x) * c.up.x + double(r.dir.y) * c.up.y + double(r.dir.z) * c.up.z) / z;
    w = {std::min(w.x0, x), std::max(w.x1, x), std::min(w.y0, y), std::max(w.y1, y)};
  }
  return w;
}

// Slab test in double: does the ray's line from org forward cross the box?
bool crosses_box(const Ray& r, const Aabb& b) {
  double t0 = 0.0, t1 = 1e300;
  const double o[3] = {r.org.x, r.org.y, r.org.z}, d[3] = {r.dir.x, r.dir.y, r.dir.z};
  const double lo[3] = {b.min.x, b.min.y, b.min.z}, hi[3] = {b.max.x, b.max.y, b.max.z};
  for (int a = 0; a < 3; ++a) {
    const double ta = (lo[a] - o[a]) / d[a], tb = (hi[a] - o[a]) / d[a];
    t0 = std::max(t0, std::min(ta, tb));
    t1 = std::min(t1, std::max(ta, tb));
  }
  return t0 <= t1;
}

double hit_fraction(const Scene& s, const std::vector<Ray>& rays) {
  const EmbreeScene es(s);
  std::vector<Hit> hits(rays.size());
  es.trace(rays, Query::ClosestHit, hits);
  return double(std::count_if(hits.begin(), hits.end(), [](const Hit& h) { return h.hit(); })) / double(rays.size());
}

}  // namespace

TEST_CASE("primary camera: the framed one fills the image with the box and the legacy one is bit-identical", "[traversal][camera]") {
  const Scene s = load_scene("cgal:bunny00", true);
  const Aabb b = s.bounds();
  RaySetOptions opt;  // 256 x 256, framed by default
  REQUIRE(opt.camera == CameraKind::Framed);

  // Legacy: the rays of the results before the framed camera, bit for bit (fingerprints
  // taken from the code of commit 556fec0), square and not.
  RaySetOptions legacy = opt;
  legacy.camera = CameraKind::Legacy;
  const RaySet old_rays = make_primary(b, legacy);
  CHECK(rays_hash(old_rays.rays) == 0x8e4a4fd6f38ec3d8ull);
  RaySetOptions legacy_wide = legacy;
  legacy_wide.width = 48;
  legacy_wide.height = 32;
  CHECK(rays_hash(make_primary(b, legacy_wide).rays) == 0xacda3b089ef1b397ull);
  const Camera lc = make_camera(b, legacy);
  CHECK(lc.kind == CameraKind::Legacy);
  CHECK(lc.shift_x == 0.f);
  CHECK(lc.shift_y == 0.f);
  CHECK(camera_fov_y_deg(lc) == Approx(45.0).epsilon(1e-6));

  // Framed: same eye and axis, the window is the box's projection, widened on one axis
  // to the (square) image and centered there.
  const RaySet framed = make_primary(b, opt);
  const Camera fc = make_camera(b, opt);
  CHECK(fc.kind == CameraKind::Framed);
  CHECK(std::memcmp(&fc.eye, &lc.eye, sizeof(Vec3)) == 0);
  CHECK(std::memcmp(&fc.forward, &lc.forward, sizeof(Vec3)) == 0);
  CHECK(fc.width == 256);
  CHECK(fc.height == 256);
  const Window box = corner_window(fc, b);
  const double half = fc.tan_half_fov_y;
  const double bx = 0.5 * (box.x1 - box.x0), by = 0.5 * (box.y1 - box.y0);
  CHECK(half == Approx(std::max(bx, by)).epsilon(1e-6));  // the larger extent fills the frame
  CHECK(fc.shift_x == Approx(0.5 * (box.x0 + box.x1)).margin(1e-6));
  CHECK(fc.shift_y == Approx(0.5 * (box.y0 + box.y1)).margin(1e-6));
  CHECK(half < lc.tan_half_fov_y);  // a tighter window than the legacy 45 degrees
  // The rays themselves: the outermost pixel centers are half a pixel inside the window,
  // so on the tight axis they lie within the box's projection and reach its edges.
  const Window rw = ray_window(fc, framed.rays);
  const double pixel = 2.0 * half / 256;
  const double tol = 1e-5 * half;
  if (bx >= by) {
    CHECK(rw.x0 == Approx(box.x0 + 0.5 * pixel).margin(tol));
    CHECK(rw.x1 == Approx(box.x1 - 0.5 * pixel).margin(tol));
  } else {
    CHECK(rw.y0 == Approx(box.y0 + 0.5 * pixel).margin(tol));
    CHECK(rw.y1 == Approx(box.y1 - 0.5 * pixel).margin(tol));
  }
  CHECK(rw.x0 >= box.x0 - tol - std::max(0.0, by - bx));
  CHECK(rw.y0 >= box.y0 - tol - std::max(0.0, bx - by));
  // The box covers more of the framed image than of the legacy one ...
  const auto box_share = [&](const RaySet& set) {
    return double(std::count_if(set.rays.begin(), set.rays.end(), [&](const Ray& r) { return crosses_box(r, b); })) /
           double(set.rays.size());
  };
  const double framed_box = box_share(framed), legacy_box = box_share(old_rays);
  INFO("box covers " << framed_box << " framed, " << legacy_box << " legacy");
  CHECK(framed_box > 0.70);
  CHECK(legacy_box < 0.55);  // measured 0.485 (framed: 0.763)
  // ... and so does the bunny: measured 33.5% of the rays hit it framed, 21.3% legacy.
  const double framed_hits = hit_fraction(s, framed.rays), legacy_hits = hit_fraction(s, old_rays.rays);
  INFO("hit fraction " << framed_hits << " framed, " << legacy_hits << " legacy");
  CHECK(framed_hits >= 0.30);
  CHECK(legacy_hits < 0.23);

  // Deterministic: the same scene gives the same rays, bit for bit.
  CHECK(rays_hash(make_primary(b, opt).rays) == rays_hash(framed.rays));
  // Names: both parse, anything else is an input error naming the valid ones.
  CHECK(parse_camera("framed") == CameraKind::Framed);
  CHECK(parse_camera("legacy") == CameraKind::Legacy);
  CHECK(to_string(CameraKind::Legacy) == "legacy");
  CHECK_THROWS_WITH(parse_camera("box"), Catch::Contains("framed, legacy"));

  // A scene whose box is a point projects to a point: the legacy window frames it.
  const Vec3 p{1.f, 2.f, 3.f};
  const Aabb point = Aabb::of_point(p);
  const Camera pc = make_camera(point, opt);
  CHECK(pc.tan_half_fov_y == make_camera(point, legacy).tan_half_fov_y);
  CHECK(pc.shift_x == 0.f);
  for (const Ray& r : make_primary(point, opt).rays) REQUIRE(std::isfinite(r.dir.x + r.dir.y + r.dir.z));
}

TEST_CASE("a placed camera: eye, target, up and fov as given, checked, and recorded", "[traversal][camera]") {
  const CameraPose p = parse_camera_pose("eye=0,1.5,8,target=0,1.2,-10,fov=70", "--camera");
  CHECK(p.eye[1] == 1.5);
  CHECK(p.target[2] == -10);
  CHECK(p.up[1] == 1);  // the default up
  CHECK(p.fov_y_deg == 70);
  CHECK(to_string(p) == "eye=0,1.5,8,target=0,1.2,-10,up=0,1,0,fov=70");
  const CameraPose q = parse_camera_pose(to_string(p), "--camera");
  CHECK(to_string(q) == to_string(p));
  CHECK(parse_camera_pose("eye=1,2,3,target=4,5,6", "x").fov_y_deg == 45);
  for (const auto& [text, why] : std::vector<std::pair<std::string, std::string>>{
           {"eye=0,1,2", "eye and target are required"},
           {"eye=0,1,2,target=0,1,2", "the eye is at the target"},
           {"eye=0,0,0,target=0,5,0", "up is along the view direction"},
           {"eye=0,0,0,target=1,0,0,fov=180", "fov must be above 0 and below 180"},
           {"eye=0,0,x,target=1,0,0", "eye: 'x' is not a number"},
           {"eye=0,0,inf,target=1,0,0", "eye: inf is not finite"},
           {"eye=0,0,target=1,0,0", "eye takes 3 numbers"},
           {"eye=0,0,0,target=1,0,0,zoom=2", "unknown key 'zoom'"},
           {"eye=0,0,0,eye=1,0,0,target=1,0,0", "eye given twice"},
           {"eye=0,0,0,,target=1,0,0", "an empty value"}}) {
    INFO(text);
    try {
      parse_camera_pose(text, "--camera");
      FAIL("accepted");
    } catch (const InputError& e) {
      CHECK(std::string(e.what()).rfind("--camera '" + text + "': " + why, 0) == 0);
    }
  }
  // The rays: from the eye, the middle of the image along target - eye, the top row
  // fov/2 above it.
  RaySetOptions ro;
  ro.width = ro.height = 64;
  ro.camera = CameraKind::Placed;
  ro.pose = parse_camera_pose("eye=1,2,3,target=1,2,-7,fov=60", "--camera");
  const Aabb box{{-1, -1, -1}, {1, 1, 1}};
  const RaySet rs = make_primary(box, ro);
  REQUIRE(rs.rays.size() == 64u * 64u);
  for (const Ray& r : rs.rays) CHECK((r.org.x == 1.f && r.org.y == 2.f && r.org.z == 3.f));
  auto angle_deg = [](Vec3 d, Vec3 e) { return std::acos(dot(normalize(d), normalize(e))) * 180.0 / 3.14159265358979; };
  // Pixels (31, 31) and (32, 32) straddle the axis: their mean direction is the axis.
  const Vec3 mid = rs.rays[31 * 64 + 31].dir + rs.rays[32 * 64 + 32].dir;
  CHECK(angle_deg(mid, {0, 0, -1}) < 1e-4);
  // Row 0's centre is (0.5 / 64 of the window) below the top edge: just under 30 degrees up.
  const Vec3 top = rs.rays[0 * 64 + 31].dir + rs.rays[0 * 64 + 32].dir;
  CHECK(angle_deg(top, {0, 0, -1}) == Approx(std::atan(std::tan(30.0 * 3.14159265358979 / 180) * 63.0 / 64.0) * 180 / 3.14159265358979).epsilon(1e-4));
  CHECK(top.y > 0.f);
  const Camera c = make_camera(box, ro);
  CHECK(c.kind == CameraKind::Placed);
  CHECK(c.pose == to_string(ro.pose));
  CHECK(camera_fov_y_deg(c) == Approx(60.0));
}

TEST_CASE("a placed camera through eval, an experiment per scene and the summary's hit fraction", "[traversal][camera]") {
  const std::string d = scratch_dir("placed_camera");
  const std::string scene = "proc:random:n=2000";
  REQUIRE(run_cmd({"build", scene, "--builder", "median", "--tree", d + "/t.bvh", "--quiet"}).code == 0);
  const std::string pose = "eye=0.5,0.5,0.5,target=0.5,0.5,0,fov=90";  // inside the unit box of random triangles
  REQUIRE(run_cmd({"eval", scene, "--tree", d + "/t.bvh", "--rays", "primary", "--width", "32", "--camera", pose,
                   "--no-embree", "--exact-rays", "0", "--json", d + "/e.json", "--quiet"}).code == 0);
  const nlohmann::json e = nlohmann::json::parse(slurp(d + "/e.json"));
  const nlohmann::json& cam = e["rays"]["primary"]["camera"];
  CHECK(cam["name"] == "placed");
  CHECK(cam["pose"] == "eye=0.5,0.5,0.5,target=0.5,0.5,0,up=0,1,0,fov=90");
  CHECK(cam["fov_deg"][1].get<double>() == Approx(90.0));
  CHECK(e["rays"]["primary"]["hit_fraction"].get<double>() > 0.0);
  const CmdResult bad = run_cmd({"eval", scene, "--tree", d + "/t.bvh", "--camera", "fisheye"});
  CHECK(bad.code == 2);
  CHECK(bad.err.find("--camera: unknown camera 'fisheye'") != std::string::npos);

  const std::string exp = d + "/x.json";
  std::ofstream(exp) << R"({"name": "x", "scenes": [")" << scene << R"(", "proc:random:n=1000"], "pipelines": ["median"],
    "rays": ["primary"], "primary_width": 16, "camera": {")" << scene << R"(": ")" << pose << R"("}})";
  const CmdResult r = run_cmd({"run", exp, "--out", d + "/out", "--quiet"});
  INFO(r.err);
  REQUIRE(r.code == 0);
  const nlohmann::json res = nlohmann::json::parse(slurp(d + "/out/results.json"));
  REQUIRE(res["results"].size() == 2);
  for (const nlohmann::json& x : res["results"])
    CHECK(x["rays"]["primary"]["camera"]["name"] == (x["scene"]["name"] == scene ? "placed" : "framed"));
  const CmdResult sum = run_cmd({"summary", d + "/out/results.json"});
  CHECK(sum.out.find("primary  hits ") != std::string::npos);
  const CmdResult md = run_cmd({"summary", d + "/out/results.json", "--markdown"});
  CHECK(md.out.find("| primary hits |") != std::string::npos);
  std::ofstream(exp) << R"({"name": "x", "scenes": [")" << scene << R"("], "pipelines": ["median"], "camera": {"elsewhere": "framed"}})";
  const CmdResult wrong = run_cmd({"run", exp, "--out", d + "/out2"});
  CHECK(wrong.code == 2);
  CHECK(wrong.err.find("camera.elsewhere: 'elsewhere' is not one of the experiment's scenes") != std::string::npos);
  // "cameras" is the same key; both at once is one line.
  std::ofstream(exp) << R"({"name": "x", "scenes": [")" << scene << R"("], "pipelines": ["median"], "cameras": {")"
                     << scene << R"(": ")" << pose << R"("}})";
  const CmdResult dry = run_cmd({"run", exp, "--dry-run"});
  INFO(dry.err);
  CHECK(dry.code == 0);
  CHECK(dry.out.find("configuration") != std::string::npos);
  std::ofstream(exp) << R"({"name": "x", "scenes": [")" << scene << R"("], "pipelines": ["median"], "camera": "framed", "cameras": "framed"})";
  const CmdResult both = run_cmd({"run", exp, "--dry-run"});
  CHECK(both.code == 2);
  CHECK(both.err.find("cameras: give \"camera\" or \"cameras\", not both") != std::string::npos);
}

TEST_CASE("eval JSON: the camera and the hit fraction of every ray set are written and schema-valid", "[traversal][camera]") {
  using namespace bvhlab::test;
  const std::string d = scratch_dir("traversal_camera");
  const std::string tree = d + "/bunny.bvh";
  REQUIRE(run_cmd({"build", "cgal:bunny00", "--builder", "binned_sah", "--tree", tree, "--quiet"}).code == 0);
  for (const char* camera : {"framed", "legacy"}) {
    INFO(camera);
    const std::string out = d + "/" + camera + ".json";
    const CmdResult r = run_cmd({"eval", "cgal:bunny00", "--tree", tree, "--rays", "primary,shadow,diffuse,ao,random",
                                 "--width", "48", "--threads", "2", "--exact-rays", "16", "--camera", camera,
                                 "--json", out, "--quiet"});
    INFO(r.err);
    REQUIRE(r.code == 0);
    const Json j = Json::parse(slurp(out));
    for (const auto& [name, set] : j["rays"].items()) {
      INFO(name);
      REQUIRE(set.contains("hit_fraction"));
      CHECK(set["hit_fraction"].get<double>() == double(set["hits"].get<uint64_t>()) / set["count"].get<double>());
      CHECK(set["reference_refused"] == 0);
      if (name == "random") {
        CHECK_FALSE(set.contains("camera"));
        continue;
      }
      const Json& c = set["camera"];
      CHECK(c["name"] == camera);
      for (const char* k : {"eye", "look_at", "forward", "right", "up"}) CHECK(c[k].size() == 3);
      CHECK(c["width"] == 48);
      CHECK(c["height"] == 48);
      CHECK(c["image_plane"]["half_width"] == c["image_plane"]["half_height"]);
      CHECK(c == j["rays"]["primary"]["camera"]);  // the secondary sets start at its hits
      if (name != "primary") CHECK(set["seeds_refused"] == 0);
    }
    const Json& fov = j["rays"]["primary"]["camera"]["fov_deg"];
    if (std::string(camera) == "legacy") CHECK(fov[1].get<double>() == Approx(45.0).epsilon(1e-6));
    else CHECK(fov[1].get<double>() < 40.0);
    // Embree's speed: its default scene flags (the robust scene is the reference of hits).
    CHECK(j["embree_native"]["scene_flags"] == "default");
    for (const auto& [name, set] : j["embree_native"]["rays"].items()) {
      CHECK(set["refused"] == 0);
      CHECK(set["partly_refused"] == false);
      CHECK(set["mrays_per_s"].get<double>() > 0.0);
    }
    const CmdResult v = run_cmd({out}, BVHLAB_SOURCE_DIR "/scripts/validate_results.py");
    INFO(v.out << v.err);
    CHECK(v.code == 0);
  }
  const CmdResult bad = run_cmd({"eval", "cgal:bunny00", "--tree", tree, "--camera", "box"});
  CHECK(bad.code == 2);
  CHECK(bad.err.find("unknown camera 'box' (valid: framed, legacy, or eye=X,Y,Z,target=X,Y,Z[,up=X,Y,Z][,fov=DEG])") != std::string::npos);
}

TEST_CASE("rays Embree refuses are counted per set and no rate is reported over them", "[traversal][embree]") {
  // Radius 1e19: the camera sits at 2.6e19 and every primary ray is beyond what Embree
  // accepts (1.844e18); random origins fill the box, so only those with all three
  // coordinates within 1.844e18 pass (about 0.18^3 of them).
  const Scene s = load_scene("proc:sphere:n=3@scale=1e19", true);
  REQUIRE(s.included_count() == 1280);
  const Tree t = median_tree(s, 4);
  EvalOptions opt = eval_options(1);
  opt.rays.width = opt.rays.height = 64;
  opt.rays.random_count = 20000;
  const EvalResult r = evaluate(s, t, ray_set_names(), opt);
  REQUIRE(r.rays.size() == 5);
  REQUIRE(r.embree_native.size() == 1);
  const auto beyond = [](float x) { return !(std::fabs(x) <= 1.844e18f); };
  uint64_t random_refused = 0;
  for (const Ray& ray : r.sets[4].rays)
    random_refused += beyond(ray.org.x) || beyond(ray.org.y) || beyond(ray.org.z);
  INFO("random rays beyond Embree's range: " << random_refused);
  REQUIRE(random_refused > 0);
  REQUIRE(random_refused < 20000);

  const EmbreeSetEval& ep = r.embree_native[0].rays[0];
  CHECK(ep.name == "primary");
  CHECK(ep.count == 64 * 64);
  CHECK(ep.refused == 64 * 64);
  CHECK(ep.hits == 0);
  CHECK_FALSE(ep.mrays_per_s.has_value());  // no rate over refusals alone
  CHECK_FALSE(ep.mrays_per_s_all_threads.has_value());
  CHECK_FALSE(ep.partly_refused());
  const EmbreeSetEval& er = r.embree_native[0].rays[4];
  CHECK(er.name == "random");
  CHECK(er.refused == random_refused);
  CHECK(er.partly_refused());
  REQUIRE(er.mrays_per_s.has_value());
  CHECK(*er.mrays_per_s > 0.0);
  // Ours traced every ray; the brute-force reference (1280 triangles) refuses none.
  CHECK(r.rays[0].count == 64 * 64);
  CHECK(r.rays[0].hits > 0);
  CHECK(r.rays[0].reference_refused == 0);
  CHECK(r.rays[0].agree_with_reference == 1.0);
  // The oracle refused every primary ray, so no secondary ray starts anywhere.
  for (size_t k : {1, 2, 3}) {
    INFO(r.rays[k].name);
    CHECK(r.rays[k].count == 0);
    CHECK(r.rays[k].seeds_refused == 64 * 64);
    CHECK_FALSE(r.rays[k].hit_fraction.has_value());
    CHECK(r.embree_native[0].rays[k].refused == 0);
    CHECK(r.embree_native[0].rays[k].mrays_per_s == 0.0);  // an empty set: 0, as for ours
  }
  CHECK(r.rays[0].seeds_refused == 0);
  CHECK(r.rays[4].seeds_refused == 0);

  // With Embree as the reference, its refusals are counted there too.
  opt.brute_force_max = 100;
  opt.embree_native = false;
  const EvalResult re = evaluate(s, t, {"primary", "random"}, opt);
  CHECK(re.rays[0].reference_kind == "embree");
  CHECK(re.rays[0].reference_refused == 64 * 64);
  CHECK(re.rays[1].reference_refused == random_refused);

  // In the JSON: a null rate, the counts, and a schema-valid result the summary reads.
  using namespace bvhlab::test;
  const std::string d = scratch_dir("traversal_refused");
  const std::string tree = d + "/sphere.bvh", out = d + "/eval.json";
  REQUIRE(run_cmd({"build", "proc:sphere:n=3@scale=1e19", "--builder", "binned_sah", "--tree", tree, "--quiet"}).code == 0);
  const CmdResult c = run_cmd({"eval", "proc:sphere:n=3@scale=1e19", "--tree", tree, "--rays", "primary,shadow,random",
                               "--width", "64", "--threads", "2", "--json", out});
  INFO(c.err);
  REQUIRE(c.code == 0);
  CHECK(c.out.find("embree refused every ray") != std::string::npos);
  const Json j = Json::parse(slurp(out));
  const Json& en = j["embree_native"]["rays"];
  CHECK(en["primary"]["mrays_per_s"].is_null());
  CHECK(en["primary"]["mrays_per_s_all_threads"].is_null());
  CHECK(en["primary"]["refused"] == 64 * 64);
  CHECK(en["random"]["partly_refused"] == true);
  CHECK(en["random"]["refused"].get<uint64_t>() > 0);
  CHECK(j["rays"]["shadow"]["seeds_refused"] == 64 * 64);
  CHECK(j["rays"]["shadow"]["hit_fraction"].is_null());
  const CmdResult v = run_cmd({out}, BVHLAB_SOURCE_DIR "/scripts/validate_results.py");
  INFO(v.out << v.err);
  CHECK(v.code == 0);
  const CmdResult sum = run_cmd({"summary", out});
  INFO(sum.err);
  CHECK(sum.code == 0);
  CHECK(sum.out.find("Embree native refused every ray") != std::string::npos);
}

namespace {

// A traversal that is wrong on purpose: every fifth ray misses.
class DroppingTracer final : public RayTracer {
 public:
  DroppingTracer(const Tree& tree, const Scene& scene) : inner_(tree, scene) {}
  void trace(std::span<const Ray> rays, Query q, std::span<Hit> hits) const override {
    inner_.trace(rays, q, hits);
    drop(hits);
  }
  void trace_parallel(std::span<const Ray> rays, Query q, std::span<Hit> hits, Executor& exec) const override {
    inner_.trace_parallel(rays, q, hits, exec);
    drop(hits);
  }
  void trace_counted(std::span<const Ray> rays, Query q, std::span<Hit> hits, std::span<RayCounters> c,
                     Executor& exec) const override {
    inner_.trace_counted(rays, q, hits, c, exec);
    drop(hits);
  }
  std::string kernel() const override { return "scalar"; }

 private:
  static void drop(std::span<Hit> hits) {
    for (size_t i = 0; i < hits.size(); i += 5) hits[i] = Hit{};
  }
  Traverser inner_;
};

// What add_evaluation prints on stderr, without the timing-noise warning (a shared or
// sanitized machine may print it for any configuration) unless `timing` is set.
std::string evaluation_warnings(Json& j, const Scene& s, const Tree& t, const EvalSpec& spec, bool timing = false) {
  std::stringstream err;
  std::streambuf* old = std::cerr.rdbuf(err.rdbuf());
  try {
    add_evaluation(j, s, t, spec, 2, 1.f, 1.f);
  } catch (...) {
    std::cerr.rdbuf(old);
    throw;
  }
  std::cerr.rdbuf(old);
  if (timing) return err.str();
  std::string out, line;
  std::istringstream lines(err.str());
  while (std::getline(lines, line))
    if (line.rfind("bvhlab: warning: noisy timings", 0) != 0) out += line + "\n";
  return out;
}

}  // namespace

TEST_CASE("a wrong traversal: one warning line per configuration, naming it, only for what the exact arbiter finds wrong", "[traversal]") {
  for (const std::string name : {"proc:random:n=30000", "proc:random:n=3000"}) {  // Embree's and brute force's
    INFO(name);
    const Scene s = load_scene(name, true);
    const Tree t = test::median_tree(s, 4);
    const DroppingTracer wrong(t, s);
    EvalSpec spec;
    spec.rays = {"primary"};
    spec.width = 32;
    spec.exact_rays = 0;
    spec.tracer = &wrong;
    Json j{{"pipeline", "median"}};
    const std::string err = evaluation_warnings(j, s, t, spec);
    const Json& p = j["rays"]["primary"];
    const uint64_t dropped = p["disagreements"].get<uint64_t>();
    REQUIRE(dropped > 0);  // some of the dropped rays hit something
    if (p["reference"] == "embree") {
      CHECK(p["arbiter"]["reference_right"] == dropped);  // Embree and the exact hit agree against us
      CHECK(p["arbiter"]["ours_right"] == 0);
      CHECK(err == "bvhlab: warning: " + std::to_string(dropped) + " of " + std::to_string(dropped) +
                       " ray(s) that differ from the reference are wrong by the exact (CGAL) closest hit on " + name +
                       " (pipeline median, layout bvh2; list them with --debug-out FILE)\n");
      CHECK_FALSE(j.contains("valid_hits"));
    } else {
      CHECK(err == "bvhlab: warning: " + std::to_string(dropped) +
                       " ray(s) disagree with brute force (bvhlab's own triangle test: a traversal bug) on " + name +
                       " (pipeline median, layout bvh2; list them with --debug-out FILE)\n");
      CHECK(j["valid_hits"] == false);
    }
    spec.quiet = true;
    Json q{{"pipeline", "median"}};
    CHECK(evaluation_warnings(q, s, t, spec).empty());
    // The correct traversal of the same tree: no warning.
    spec.quiet = false;
    spec.tracer = nullptr;
    Json ok{{"pipeline", "median"}};
    CHECK(evaluation_warnings(ok, s, t, spec).empty());
    CHECK(ok["rays"]["primary"]["disagreements"] == 0);
  }
}

namespace {

// A traversal whose timings are noisy on purpose: each timed call sleeps, one of the
// single-thread ones long enough to take four times as long as the others, and the
// parallel ones longer than those. The parallel call traces on one thread, so that it
// stays slower than the single-thread one however slow the build; the long call scales
// with the trace's own time (a sanitized trace can outlast fixed sleeps).
class NoisyTracer final : public RayTracer {
 public:
  NoisyTracer(const Tree& tree, const Scene& scene) : inner_(tree, scene) {}
  void trace(std::span<const Ray> rays, Query q, std::span<Hit> hits) const override {
    const auto start = std::chrono::steady_clock::now();
    inner_.trace(rays, q, hits);
    const auto traced = std::chrono::steady_clock::now() - start;
    // The call's whole time: the trace and 3 ms, four times that on the third call.
    const auto total = (++calls_ == 3 ? 4 : 1) * (traced + std::chrono::milliseconds(3));
    std::this_thread::sleep_for(total - traced);
  }
  void trace_parallel(std::span<const Ray> rays, Query q, std::span<Hit> hits, Executor& exec) const override {
    (void)exec;
    inner_.trace(rays, q, hits);
    std::this_thread::sleep_for(std::chrono::milliseconds(6));
  }
  void trace_counted(std::span<const Ray> rays, Query q, std::span<Hit> hits, std::span<RayCounters> c,
                     Executor& exec) const override {
    inner_.trace_counted(rays, q, hits, c, exec);
  }
  std::string kernel() const override { return "scalar"; }

 private:
  mutable int calls_ = 0;
  Traverser inner_;
};

}  // namespace

TEST_CASE("timings: trace_runs timed runs, each rate's spread, and noisy ones marked with one warning", "[traversal][timing]") {
  const Scene s = load_scene("proc:random:n=3000", true);
  const Tree t = test::median_tree(s, 4);
  const NoisyTracer noisy(t, s);
  EvalSpec spec;
  spec.rays = {"primary"};
  spec.width = 32;
  spec.exact_rays = 0;
  spec.trace_runs = 7;
  spec.tracer = &noisy;
  Json j{{"pipeline", "median"}};
  const std::string err = evaluation_warnings(j, s, t, spec, true);
  const Json& p = j["rays"]["primary"];
  CHECK(p["trace_runs"] == 7);
  const double median = p["mrays_per_s"].get<double>();
  const double slowest = p["mrays_per_s_range"]["slowest"].get<double>(), fastest = p["mrays_per_s_range"]["fastest"].get<double>();
  CHECK(slowest <= median);
  CHECK(median <= fastest);
  CHECK(slowest * 1.5 < fastest);  // the long run
  CHECK(p["timing_noisy"] == true);
  const std::vector<std::string> why = p["timing_noise"].get<std::vector<std::string>>();
  // This machine's own noise may add "all threads: slowest run ..." between the two.
  REQUIRE(why.size() >= 2);
  CHECK(why.front().rfind("1 thread: slowest run ", 0) == 0);
  CHECK(why.back() == "all threads slower than 1 thread");
  std::string listed;
  for (const std::string& w : why) listed += (listed.empty() ? "primary " : "; primary ") + w;
  CHECK(err == "bvhlab: warning: noisy timings (marked rays.<set>.timing_noisy; more runs with --trace-runs N): " + listed +
                   " on proc:random:n=3000 (pipeline median, layout bvh2)\n");
  // The same tree traced by bvhlab's kernel on this small set: runs under 2 ms are not
  // judged (a sanitized build can take longer than that, so only in release).
  spec.tracer = nullptr;
  Json quiet{{"pipeline", "median"}};
  const std::string fast = evaluation_warnings(quiet, s, t, spec, true);
  if (!test::kSanitized) {
    CHECK(fast.empty());
    CHECK(quiet["rays"]["primary"]["timing_noisy"] == false);
  }
  CHECK(quiet["rays"]["primary"]["trace_runs"] == 7);
}

}  // namespace test_traversal_cases

namespace test_traversal_ray_files {

using namespace bvhlab;
using bvhlab::test::run_cmd;
using bvhlab::test::scratch_dir;
using bvhlab::test::slurp;

// An .npy float32 (N, 8) of `rays`, as numpy.save writes it.
std::string ray_npy(const std::vector<Ray>& rays, const std::string& descr = "'<f4'", int cols = 8) {
  std::string out = npy_header(descr, "(" + std::to_string(rays.size()) + ", " + std::to_string(cols) + ")");
  for (const Ray& r : rays) {
    const float row[8] = {r.org.x, r.org.y, r.org.z, r.tmin, r.dir.x, r.dir.y, r.dir.z, r.tmax};
    out.append(reinterpret_cast<const char*>(row), sizeof(float) * size_t(cols));
  }
  return out;
}

TEST_CASE("ray files: an .npy of rays traced as rays.file, the answers written as .npy, bit for bit the generated "
          "rays' answers; bad files one line, exit 2",
          "[traversal][ray_file]") {
  const std::string d = scratch_dir("ray_files");
  REQUIRE(run_cmd({"build", "cgal:bunny00", "--builder", "binned_sah", "--tree", d + "/t.bvh", "--quiet"}).code == 0);
  const std::vector<std::string> fast = {"--no-embree", "--exact-rays", "0", "--trace-runs", "1", "--quiet"};
  auto eval = [&](std::vector<std::string> extra) {
    std::vector<std::string> a = {"eval", "cgal:bunny00", "--tree", d + "/t.bvh"};
    a.insert(a.end(), extra.begin(), extra.end());
    a.insert(a.end(), fast.begin(), fast.end());
    return run_cmd(a);
  };
  // The primary rays eval makes at 16 x 16, and their answers.
  REQUIRE(eval({"--rays", "primary", "--width", "16", "--json", d + "/p.json", "--hits-out", d + "/p.npy"}).code == 0);
  const Scene s = load_scene("cgal:bunny00", true);
  RaySetOptions ro;
  ro.width = ro.height = 16;
  const RaySet primary = make_primary(s.bounds(), ro);
  std::ofstream(d + "/rays.npy", std::ios::binary) << ray_npy(primary.rays);
  // The same rays from the file: rays.file alone (no --rays), the same answers.
  const auto r = eval({"--ray-file", d + "/rays.npy", "--json", d + "/f.json", "--hits-out", d + "/f.npy"});
  INFO(r.err);
  REQUIRE(r.code == 0);
  const nlohmann::json f = nlohmann::json::parse(slurp(d + "/f.json")), p = nlohmann::json::parse(slurp(d + "/p.json"));
  REQUIRE(f["rays"].size() == 1);
  const nlohmann::json& fs = f["rays"]["file"];
  CHECK(fs["count"] == primary.rays.size());
  CHECK(fs["query"] == "closest");
  CHECK(fs["hits"] == p["rays"]["primary"]["hits"]);
  CHECK(fs["node_tests"] == p["rays"]["primary"]["node_tests"]);
  CHECK(fs["agree_with_reference"] == 1.0);
  CHECK_FALSE(fs.contains("camera"));
  const std::string ph = slurp(d + "/p.npy"), fh = slurp(d + "/f.npy");
  CHECK(ph == fh);  // same header (same count), same records
  const NpyHeader h = parse_npy_header(fh, "f.npy");
  CHECK(h.descr == "[('tri', '<u4'), ('t', '<f4'), ('u', '<f4'), ('v', '<f4')]");
  REQUIRE(h.shape == std::vector<uint64_t>{primary.rays.size()});
  REQUIRE(fh.size() == h.data_offset + 16 * primary.rays.size());
  CHECK(h.data_offset % 64 == 0);
  std::vector<Hit> hits(primary.rays.size());
  std::memcpy(hits.data(), fh.data() + h.data_offset, 16 * hits.size());
  Executor exec(2);
  const Tree t = Pipeline::parse("binned_sah").run(s, make_build_input(s), exec);
  const Traverser trav(t, s);
  size_t differ = 0;
  for (size_t i = 0; i < hits.size(); ++i) {
    const Hit want = trav.closest_hit(primary.rays[i]);
    differ += want.tri != hits[i].tri || std::memcmp(&want.t, &hits[i].t, 4) != 0;
  }
  CHECK(differ == 0);
  // Any hit: occluded exactly where the closest-hit ray hits; with named sets beside the
  // file, one answers file per set.
  REQUIRE(eval({"--ray-file", d + "/rays.npy", "--ray-query", "any", "--rays", "primary", "--width", "16", "--json",
                d + "/a.json", "--hits-out", d + "/a.npy"})
              .code == 0);
  const nlohmann::json a = nlohmann::json::parse(slurp(d + "/a.json"));
  CHECK(a["rays"]["file"]["query"] == "any");
  CHECK(a["rays"]["file"]["hits"] == fs["hits"]);
  CHECK(slurp(d + "/a.primary.npy") == ph);
  const std::string ah = slurp(d + "/a.file.npy");
  REQUIRE(ah.size() == fh.size());
  for (size_t i = 0; i < hits.size(); ++i) {
    uint32_t tri = 0;
    std::memcpy(&tri, ah.data() + h.data_offset + 16 * i, 4);
    CHECK((tri == kNoHit) == !hits[i].hit());
  }
  // Bad files and options: one line naming the input, exit 2, no result written.
  Ray nan_ray = primary.rays[0];
  nan_ray.org.x = std::numeric_limits<float>::quiet_NaN();
  Ray backwards = primary.rays[0];
  backwards.tmax = -1.f;
  std::ofstream(d + "/f8.npy", std::ios::binary) << ray_npy({}, "'<f8'");
  std::ofstream(d + "/cols7.npy", std::ios::binary) << ray_npy(primary.rays, "'<f4'", 7);
  std::ofstream(d + "/nan.npy", std::ios::binary) << ray_npy({primary.rays[0], nan_ray});
  std::ofstream(d + "/back.npy", std::ios::binary) << ray_npy({backwards});
  const std::string whole = ray_npy(primary.rays);
  std::ofstream(d + "/short.npy", std::ios::binary) << whole.substr(0, whole.size() - 20);
  std::ofstream(d + "/text.npy") << "origin,direction\n";
  const std::vector<std::pair<std::vector<std::string>, std::string>> bad = {
      {{"--ray-file", d + "/none.npy"}, "none.npy: cannot read the ray file"},
      {{"--ray-file", d + "/f8.npy"}, "f8.npy: the rays must be float32 ('<f4'), the file holds '<f8'"},
      {{"--ray-file", d + "/cols7.npy"}, "cols7.npy: the rays must be an array of shape (N, 8)"},
      {{"--ray-file", d + "/nan.npy"}, "nan.npy: ray 1 (row 1): its origin is not finite"},
      {{"--ray-file", d + "/back.npy"}, "back.npy: ray 0 (row 0): tmax must be at least tmin"},
      {{"--ray-file", d + "/short.npy"}, "short.npy: the file holds 255 of its 256 rays (cut short)"},
      {{"--ray-file", d + "/text.npy"}, "text.npy: not a .npy file"},
      {{"--ray-file", d + "/rays.npy", "--ray-query", "nearest"}, "--ray-query nearest: closest or any"},
      {{"--ray-query", "any"}, "--ray-query: applies to the rays of --ray-file, which are not given"},
  };
  for (const auto& [args, msg] : bad) {
    std::vector<std::string> with = args;
    with.insert(with.end(), {"--json", d + "/bad.json"});
    const auto b = eval(with);
    INFO(b.err);
    CHECK(b.code == 2);
    CHECK(b.err.find(msg) != std::string::npos);
    CHECK(std::count(b.err.begin(), b.err.end(), '\n') == 1);
    CHECK_FALSE(std::filesystem::exists(d + "/bad.json"));
  }
}


TEST_CASE("eval --embree-accel: each accelerator's build, memory and rates beside Embree's default, bad lists refused",
          "[traversal][embree]") {
  using test::run_cmd;
  const std::string d = test::scratch_dir("embree_accel");
  const std::string scene = "proc:random:n=4000";
  REQUIRE(run_cmd({"build", scene, "--builder", "binned_sah", "--tree", d + "/t.bvh", "--quiet"}).code == 0);
  REQUIRE(run_cmd({"eval", scene, "--tree", d + "/t.bvh", "--rays", "primary,shadow", "--width", "32",
                   "--embree-accel", "bvh4.triangle4,qbvh8.triangle4i", "--exact-rays", "0", "--trace-runs", "1",
                   "--json", d + "/e.json", "--quiet"})
              .code == 0);
  const nlohmann::json e = nlohmann::json::parse(test::slurp(d + "/e.json"));
  const nlohmann::json& n = e["embree_native"];
  CHECK(n["accel"] == "default");
  CHECK(n["memory_bytes"].get<int64_t>() > 0);
  REQUIRE(n["accels"].size() == 2);
  CHECK(n["accels"][0]["accel"] == "bvh4.triangle4");
  CHECK(n["accels"][1]["accel"] == "qbvh8.triangle4i");
  for (const auto& a : n["accels"]) {
    INFO(a.dump());
    CHECK(a["quality"] == "medium");
    CHECK(a["scene_flags"] == "default");
    CHECK(a["memory_bytes"].get<int64_t>() > 0);
    CHECK(a["build_time_ms"]["min"].get<double>() > 0.0);
    for (const char* set : {"primary", "shadow"}) {
      CHECK(a["rays"][set]["hits"] == n["rays"][set]["hits"]);  // the same answers, from another tree
      CHECK(a["rays"][set]["mrays_per_s"].get<double>() > 0.0);
    }
  }
  // Quantized nodes and index leaves hold less than the default BVH8 of triangle4.
  CHECK(n["accels"][1]["memory_bytes"].get<int64_t>() < n["memory_bytes"].get<int64_t>());
  for (const auto& [list, msg] : std::vector<std::pair<std::string, std::string>>{
           {"bvh9", "--embree-accel: Embree accelerator 'bvh9': unknown; one of default, "},
           {"default", "'default' is timed always"},
           {"bvh4.triangle4,bvh4.triangle4", "'bvh4.triangle4' given twice"}}) {
    const test::CmdResult bad = run_cmd({"eval", scene, "--tree", d + "/t.bvh", "--embree-accel", list});
    INFO(bad.err);
    CHECK(bad.code == 2);
    CHECK(bad.err.find(msg) != std::string::npos);
  }
  const test::CmdResult off =
      run_cmd({"eval", scene, "--tree", d + "/t.bvh", "--embree-accel", "bvh4.triangle4", "--no-embree"});
  CHECK(off.code == 2);
  CHECK(off.err.find("needs Embree's baseline") != std::string::npos);
}

}  // namespace test_traversal_ray_files
