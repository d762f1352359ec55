// sbvh (builders/sbvh.cpp, Stich et al. 2009): what the registry-wide checks of
// test_builders.cpp do not see. Spatial splits cover the triangles they cut, set flag
// bit 0 only when references repeat, stay within the reference budget, lower the SAH
// where triangles are long and diagonal, never put a triangle twice in a leaf, and give
// the same bytes at any thread count. The shared clip (core/clip.hpp) is tested here
// too, since sbvh is its third user. Scenes are small: the ASan build runs this file.
#include <catch2/catch.hpp>

#include <algorithm>
#include <random>
#include <string>
#include <vector>

#include "builders/builder.hpp"
#include "builders/sbvh.hpp"
#include "core/check_tree.hpp"
#include "core/clip.hpp"
#include "core/error.hpp"
#include "core/executor.hpp"
#include "core/tree_io.hpp"
#include "metrics/sah.hpp"

// Each test file's names live in a namespace of their own, so that the files can be
// compiled together (tests/CMakeLists.txt: a unity build).
namespace test_sbvh_cases {

using namespace bvhlab;

namespace {

// Long diagonal slivers through a box, with small triangles between them: the case
// spatial splits exist for (every object split of the slivers overlaps).
Scene diagonal_scene(uint32_t slivers, uint32_t small, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(0.f, 1.f), d(-0.01f, 0.01f);
  Scene s;
  s.name = "test:diagonal";
  for (uint32_t i = 0; i < slivers; ++i) {
    const Vec3 a{u(rng) * 0.2f, u(rng), u(rng) * 0.2f}, b{0.8f + u(rng) * 0.2f, u(rng), 0.8f + u(rng) * 0.2f};
    s.triangles.push_back({a, b, b + Vec3{0.f, 0.02f, 0.f}});
  }
  for (uint32_t i = 0; i < small; ++i) {
    const Vec3 c{u(rng), u(rng), u(rng)};
    s.triangles.push_back({c, c + Vec3{d(rng), d(rng), d(rng)}, c + Vec3{d(rng), d(rng), d(rng)}});
  }
  s.classify();
  return s;
}

Tree build(const std::string& pipeline, const Scene& scene, unsigned threads = 2) {
  Executor exec(threads, /*keep_arena_size=*/true);
  return Pipeline::parse(pipeline).run(scene, make_build_input(scene), exec);
}

std::string first_lines(const std::vector<std::string>& v) {
  std::string s;
  for (size_t i = 0; i < v.size() && i < 5; ++i) s += v[i] + "\n";
  return s;
}

}  // namespace

TEST_CASE("sbvh: valid, covering tree on long diagonal triangles, flag bit 0 set", "[sbvh]") {
  const Scene s = diagonal_scene(300, 3000, 1);
  for (const std::string p : {"sbvh", "sbvh:alpha=0,spatial_bins=64", "sbvh:max_leaf_size=1", "sbvh:min_leaf_size=4"}) {
    INFO(p);
    const Tree t = build(p, s);
    const auto v = check_tree(t, s, Pipeline::parse(p).common().max_leaf_size);
    INFO(first_lines(v));
    CHECK(v.empty());
    CHECK(t.refs.size() > s.included_count());
    CHECK(t.spatial_splits);
  }
}

TEST_CASE("sbvh: no spatial splits when alpha is 1 or the budget has no room", "[sbvh]") {
  const Scene s = diagonal_scene(300, 3000, 2);
  for (const std::string p : {"sbvh:alpha=1", "sbvh:budget=1"}) {
    INFO(p);
    const Tree t = build(p, s);
    CHECK(check_tree(t, s, 8).empty());
    CHECK(t.refs.size() == s.included_count());
    CHECK(!t.spatial_splits);
  }
}

TEST_CASE("sbvh: the budget bounds the references", "[sbvh]") {
  const Scene s = diagonal_scene(600, 1000, 3);
  for (const float budget : {1.05f, 1.3f, 2.f}) {
    INFO("budget " << budget);
    const Tree t = build("sbvh:alpha=0,budget=" + std::to_string(budget), s);
    CHECK(check_tree(t, s, 8).empty());
    CHECK(t.refs.size() > s.included_count());
    CHECK(double(t.refs.size()) <= std::floor(double(budget) * s.included_count()));
  }
}

TEST_CASE("sbvh: SAH below binned_sah's where triangles are long and diagonal", "[sbvh]") {
  const Scene s = diagonal_scene(300, 3000, 4);
  const double sbvh = sah_cost(build("sbvh", s)).cost, binned = sah_cost(build("binned_sah", s)).cost;
  INFO("sbvh " << sbvh << ", binned_sah " << binned);
  CHECK(sbvh < 0.9 * binned);
}

TEST_CASE("sbvh: the same bytes at 1, 2 and 8 threads", "[sbvh]") {
  // Big enough for subtree tasks (over 4,096 references) and spatial splits in them.
  const Scene s = diagonal_scene(2000, 20000, 5);
  const uint64_t h = scene_hash(s);
  const std::string one = encode_tree(build("sbvh", s, 1), s.triangle_count(), h);
  for (unsigned threads : {2u, 8u}) {
    INFO(threads << " threads");
    CHECK(encode_tree(build("sbvh", s, threads), s.triangle_count(), h) == one);
  }
}

TEST_CASE("sbvh: no triangle twice in one leaf", "[sbvh]") {
  const Scene s = diagonal_scene(300, 3000, 6);
  for (const std::string p : {"sbvh:alpha=0", "sbvh:alpha=0,max_leaf_size=32,ci=4"}) {
    INFO(p);
    const Tree t = build(p, s);
    REQUIRE(t.spatial_splits);
    for (const Node& n : t.nodes) {
      if (!n.is_leaf()) continue;
      std::vector<uint32_t> ids(t.refs.begin() + n.first, t.refs.begin() + n.first + n.count);
      std::sort(ids.begin(), ids.end());
      CHECK(std::adjacent_find(ids.begin(), ids.end()) == ids.end());
    }
  }
}

TEST_CASE("sbvh: a budget beyond the reference limit is refused by name", "[sbvh]") {
  CHECK(sbvh_reference_capacity(1000, 2.f) == 2000);
  CHECK(sbvh_reference_capacity(1000, 1.f) == 1000);
  try {
    sbvh_reference_capacity(uint32_t(1) << 26, 64.f);
    FAIL("no error");
  } catch (const InputError& e) {
    const std::string m = e.what();
    INFO(m);
    CHECK(m.find("sbvh") != std::string::npos);
    CHECK(m.find("budget=64") != std::string::npos);
    CHECK(m.find("67108864 triangles") != std::string::npos);
  }
}

TEST_CASE("clip_polygon: both sides, vertices on the plane in both, crossings on the plane", "[sbvh][clip]") {
  const ClipPolygon t = ClipPolygon::of(Triangle{{0, 0, 0}, {2, 0, 0}, {0, 2, 0}});
  ClipPolygon below, above;
  REQUIRE(clip_polygon(t, 0, 1.0, &below, &above));
  CHECK(below.n == 4);
  CHECK(above.n == 3);
  CHECK(polygon_area(below) + polygon_area(above) == Approx(polygon_area(t)));
  CHECK(polygon_area(above) == Approx(0.5));
  double lo[3], hi[3];
  polygon_bounds(above, lo, hi);
  CHECK(lo[0] == 1.0);
  polygon_bounds(below, lo, hi);
  CHECK(hi[0] == 1.0);
  // A plane through a vertex: that vertex goes to both sides, no rounded copy of it.
  REQUIRE(clip_polygon(t, 0, 2.0, &below, &above));
  CHECK(below.n == 3);
  CHECK(above.n == 1);
  REQUIRE(clip_polygon(t, 0, 1.0, nullptr, &above));
  CHECK(above.n == 3);
}

}  // namespace test_sbvh_cases
