// Specifics of ploc (builders/ploc.cpp); the registry-wide validity, brute-force hit,
// determinism, stress and layout checks pick it up by its registration. Here: the
// pairing on a hand-made row, radii at both ends of the range, quality against lbvh,
// the same bytes at any thread count where the cluster array spans several chunks,
// and parameter errors.
#include <catch2/catch.hpp>

#include <cmath>
#include <random>
#include <string>

#include "builders/builder.hpp"
#include "core/check_tree.hpp"
#include "core/error.hpp"
#include "core/tree_io.hpp"
#include "datasets/scenes.hpp"
#include "metrics/sah.hpp"

// Each test file's names live in a namespace of their own, so that the files can be
// compiled together (tests/CMakeLists.txt: a unity build).
namespace test_ploc_cases {

using namespace bvhlab;

namespace {

Scene scene_of(std::string name, std::vector<Triangle> tris) {
  Scene s;
  s.name = std::move(name);
  s.triangles = std::move(tris);
  s.classify();
  return s;
}

// Small triangles in clumps of varying density: more than one 16,384-cluster chunk,
// so the neighbour search crosses chunk edges.
Scene clumps(uint32_t n, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(0.f, 1.f), d(-0.01f, 0.01f);
  std::vector<Triangle> t;
  for (uint32_t i = 0; i < n; ++i) {
    const float k = float(i % 7);
    const Vec3 c{u(rng) * (1.f + k), u(rng) * 0.3f, u(rng) / (1.f + k)};
    t.push_back({c + Vec3{d(rng), d(rng), d(rng)}, c + Vec3{d(rng), d(rng), d(rng)}, c + Vec3{d(rng), d(rng), d(rng)}});
  }
  return scene_of("test:clumps", std::move(t));
}

Tree build(const std::string& pipeline, const Scene& s, unsigned threads = 2) {
  Executor exec(threads, /*keep_arena_size=*/true);
  return Pipeline::parse(pipeline).run(s, make_build_input(s), exec);
}

void require_valid(const std::string& pipeline, const Tree& t, const Scene& s) {
  const auto errors = check_tree(t, s, Pipeline::parse(pipeline).common().max_leaf_size);
  INFO(pipeline << " on " << s.name << ": " << (errors.empty() ? std::string() : errors.front()));
  REQUIRE(errors.empty());
}

std::string input_error(const std::string& pipeline) {
  try {
    Pipeline::parse(pipeline);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST_CASE("ploc pairs mutual nearest neighbours: a row of four gives ((0 1) (2 3))", "[ploc]") {
  // Unit triangles at x = 0, 1.5, 5, 6.5: 0-1 and 2-3 are mutual nearest, 1-2 is not.
  std::vector<Triangle> t;
  for (float x : {0.f, 1.5f, 5.f, 6.5f}) t.push_back({{x, 0, 0}, {x + 1, 0, 0}, {x, 1, 0}});
  const Scene s = scene_of("test:row", t);
  const Tree tree = build("ploc:max_leaf_size=1", s);
  require_valid("ploc:max_leaf_size=1", tree, s);
  REQUIRE(tree.nodes.size() == 7);
  const Node& root = tree.nodes[0];
  REQUIRE(!root.is_leaf());
  for (uint32_t side = 0; side < 2; ++side) {
    const Node& pair = tree.nodes[root.first + side];
    REQUIRE(!pair.is_leaf());
    uint32_t ids[2];
    for (uint32_t k = 0; k < 2; ++k) {
      const Node& leaf = tree.nodes[pair.first + k];
      REQUIRE(leaf.count == 1);
      ids[k] = tree.refs[leaf.first];
    }
    CHECK(std::min(ids[0], ids[1]) == 2 * side);
    CHECK(std::max(ids[0], ids[1]) == 2 * side + 1);
  }
  // With the default leaf size the SAH keeps both triangles of a pair in one leaf at most.
  require_valid("ploc", build("ploc", s), s);
}

TEST_CASE("ploc radii 1, 16 and 256 and its options give valid trees; a wider window is better", "[ploc]") {
  const Scene bunny = load_scene("cgal:bunny00", true);
  const Scene many = clumps(40000, 3);
  double sah_r1 = 0, sah_r16 = 0;
  for (const char* p : {"ploc:radius=1", "ploc", "ploc:radius=256", "ploc:bits=63", "ploc:collapse=none",
                        "ploc:max_leaf_size=1", "ploc:min_leaf_size=4,max_leaf_size=4", "ploc:ct=0"}) {
    for (const Scene* s : {&bunny, &many}) {
      const Tree t = build(p, *s);
      require_valid(p, t, *s);
      if (s == &bunny && std::string(p) == "ploc:radius=1") sah_r1 = sah_cost(t).cost;
      if (s == &bunny && std::string(p) == "ploc") sah_r16 = sah_cost(t).cost;
    }
  }
  INFO("bunny SAH: radius 1 " << sah_r1 << ", radius 16 " << sah_r16);
  CHECK(sah_r16 < sah_r1);
}

// Measured: 0.93x lbvh and 1.08x binned_sah on both meshes (docs/builders.md; on the
// architectural scenes ploc is below binned_sah).
TEST_CASE("ploc's SAH is well below lbvh's and within 10% of binned_sah's on meshes", "[ploc]") {
  for (const char* name : {"cgal:bunny00", "cgal:fandisk"}) {
    const Scene s = load_scene(name, true);
    const double ploc = sah_cost(build("ploc", s)).cost;
    const double lbvh = sah_cost(build("lbvh", s)).cost;
    const double binned = sah_cost(build("binned_sah", s)).cost;
    INFO(name << ": ploc " << ploc << ", lbvh " << lbvh << ", binned_sah " << binned);
    CHECK(ploc < 0.95 * lbvh);
    CHECK(ploc < 1.10 * binned);
  }
}

// The 4-lane search quantizes the distance (2^-17 relative at radius 16, 2^-13 at 256)
// and settles what it cannot tell apart by index gap; the exact double search is the
// reference. Measured: the same SAH at radius 4 and 16 on both scenes below (and within
// 0.03% on the subdivided elephant), so the quantization is not why meshes trail
// binned_sah; at 64 (2^-15) the bunny is within 0.02%, the clumps of near-identical
// triangles 0.47% above the exact search.
TEST_CASE("ploc's 4-lane search builds trees of the exact search's SAH", "[ploc]") {
  const Scene bunny = load_scene("cgal:bunny00", true);
  const Scene many = clumps(40000, 5);
  for (const char* radius : {"4", "16", "64"}) {
    const double tolerance = std::string(radius) == "64" ? 1e-2 : 1e-3;
    for (const Scene* s : {&bunny, &many}) {
      const std::string simd = std::string("ploc:radius=") + radius;
      const double fast = sah_cost(build(simd, *s)).cost;
      const double exact = sah_cost(build(simd + ",search=exact", *s)).cost;
      INFO(s->name << " radius " << radius << ": simd " << fast << ", exact " << exact);
      CHECK(std::abs(fast - exact) <= tolerance * exact);
    }
  }
}

TEST_CASE("ploc gives the same bytes at 1, 2 and 8 threads across chunk edges", "[ploc]") {
  const Scene s = clumps(50000, 9);
  for (const char* p : {"ploc:radius=1", "ploc:radius=4", "ploc:radius=64"}) {
    INFO(p);
    const std::string one = encode_tree(build(p, s, 1), s.triangle_count(), 0);
    for (unsigned threads : {2u, 8u}) CHECK(encode_tree(build(p, s, threads), s.triangle_count(), 0) == one);
  }
}

TEST_CASE("ploc parameter errors are InputErrors naming key and range", "[ploc]") {
  for (const char* bad : {"ploc:radius=0", "ploc:radius=257", "ploc:radius=x", "ploc:radius=2.5"}) {
    const std::string m = input_error(bad);
    INFO(bad << " -> " << m);
    CHECK(m.find("radius") != std::string::npos);
    CHECK(m.find("1..256") != std::string::npos);
  }
  CHECK(input_error("ploc:bits=31").find("30|63") != std::string::npos);
  CHECK(input_error("ploc:collapse=full").find("sah|none") != std::string::npos);
  CHECK(input_error("ploc:search=fast").find("simd|exact") != std::string::npos);
  CHECK(input_error("ploc:radious=8").find("unknown key 'radious'") != std::string::npos);
  CHECK(input_error("ploc:max_leaf_size=4,min_leaf_size=5").find("min_leaf_size") != std::string::npos);
  CHECK_NOTHROW(Pipeline::parse("ploc:radius=1"));
  CHECK_NOTHROW(Pipeline::parse("ploc:radius=256+treelet"));
}

}  // namespace test_ploc_cases
