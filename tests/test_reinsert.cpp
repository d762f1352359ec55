// The reinsert pass (builders/reinsert.cpp) beyond what registration gives it (validity,
// brute-force hits, determinism and stress of B+reinsert for every builder B): it never
// raises the SAH whatever tree it gets, it does lower a Morton tree's, it keeps leaf
// sizes and spatial-split references, and iterations=0 leaves the tree as it was.
// Scenes stay small (a few thousand to 20k triangles): the ASan build runs these too.
#include <catch2/catch.hpp>

#include <string>

#include "builders/builder.hpp"
#include "builders/reinsert.hpp"
#include "core/tree_io.hpp"
#include "datasets/scenes.hpp"
#include "metrics/sah.hpp"

// Each test file's names live in a namespace of their own, so that the files can be
// compiled together (tests/CMakeLists.txt: a unity build).
namespace test_reinsert_cases {

using namespace bvhlab;

namespace {

Tree build(const std::string& pipeline, const Scene& scene) {
  Executor exec(2);
  return Pipeline::parse(pipeline).run(scene, make_build_input(scene), exec);
}

void require_valid(const Tree& t, const Scene& s, uint32_t max_leaf) {
  const auto errors = check_tree(t, s, max_leaf);
  INFO((errors.empty() ? std::string() : errors.front()));
  REQUIRE(errors.empty());
}

const std::vector<Scene>& scenes() {
  static const std::vector<Scene> v = [] {
    std::vector<Scene> s;
    for (const char* name : {"cgal:fandisk", "proc:random:n=8000", "proc:teapot_in_stadium:n=40", "proc:soup:n=40"})
      s.push_back(load_scene(name, true));
    return s;
  }();
  return v;
}

}  // namespace

TEST_CASE("reinsert never raises the SAH of any builder's tree and keeps it valid", "[reinsert]") {
  for (const Scene& s : scenes())
    for (const char* b : {"lbvh", "binned_sah", "median", "sweep_sah", "embree_low", "lbvh+treelet"}) {
      INFO(b << " on " << s.name);
      const Tree before = build(b, s);
      const Tree after = build(std::string(b) + "+reinsert", s);
      require_valid(after, s, 8);
      CHECK(sah_cost(after).cost <= sah_cost(before).cost);
    }
}

TEST_CASE("reinsert lowers the SAH of a Morton tree", "[reinsert]") {
  for (const Scene& s : scenes()) {
    INFO(s.name);
    const double lbvh = sah_cost(build("lbvh", s)).cost;
    // The scanned mesh, the random soup and the stadium give a Morton tree room (the
    // quad grid's Morton tree is near its best already); the bound is loose enough to
    // hold for any reasonable default.
    const bool has_room = s.name.find("soup") == std::string::npos;
    CHECK(sah_cost(build("lbvh+reinsert", s)).cost <= (has_room ? 0.98 : 1.0) * lbvh);
    CHECK(sah_cost(build("lbvh+treelet+reinsert", s)).cost <= sah_cost(build("lbvh+treelet", s)).cost);
  }
}

TEST_CASE("reinsert respects max_leaf_size and min_leaf_size", "[reinsert]") {
  const Scene& s = scenes().front();
  for (uint32_t max_leaf : {1u, 2u, 16u}) {
    INFO("max_leaf_size " << max_leaf);
    const std::string p = "lbvh:collapse=none,max_leaf_size=" + std::to_string(max_leaf) + "+reinsert:batch=0.2";
    const Tree t = build(p, s);
    require_valid(t, s, max_leaf);
    for (const Node& n : t.nodes) CHECK(n.count <= max_leaf);
  }
  const Tree t = build("binned_sah:max_leaf_size=6,min_leaf_size=3+reinsert", s);
  require_valid(t, s, 6);
}

TEST_CASE("reinsert keeps spatial-split trees valid, with their references", "[reinsert]") {
  const Scene& s = scenes()[2];  // large stadium triangles: the splits have something to cut
  for (const char* b : {"lbvh:split=0.3", "embree_high"}) {
    INFO(b);
    const Tree before = build(b, s);
    const Tree after = build(std::string(b) + "+reinsert", s);
    REQUIRE(after.spatial_splits);
    require_valid(after, s, 8);
    CHECK(after.refs.size() == before.refs.size());
    CHECK(sah_cost(after).cost <= sah_cost(before).cost);
  }
}

TEST_CASE("reinsert with iterations=0 keeps the tree, and the typed API matches the pipeline", "[reinsert]") {
  for (const Scene& s : scenes()) {
    INFO(s.name);
    const Tree before = build("lbvh", s);
    CHECK(encode_tree(build("lbvh+reinsert:iterations=0", s), s.triangle_count(), 0) ==
          encode_tree(before, s.triangle_count(), 0));
    Tree typed = before;
    Executor exec(1);
    reinsert_pass(typed, CommonConfig{}, ReinsertConfig{}, exec);
    CHECK(encode_tree(typed, s.triangle_count(), 0) == encode_tree(build("lbvh+reinsert", s), s.triangle_count(), 0));
  }
}

TEST_CASE("reinsert on trees too small to move anything, and with ct = 0", "[reinsert]") {
  for (const char* name : {"proc:single", "proc:random:n=2", "proc:random:n=3", "proc:identical:n=50"}) {
    const Scene s = load_scene(name, true);
    INFO(name);
    require_valid(build("lbvh:max_leaf_size=1+reinsert", s), s, 1);
  }
  const Scene& s = scenes().front();
  const Tree before = build("lbvh:ct=0", s);
  const Tree after = build("lbvh:ct=0+reinsert", s);
  require_valid(after, s, 8);
  CHECK(sah_cost(after, 0.f, 1.f).cost <= sah_cost(before, 0.f, 1.f).cost);
}

}  // namespace test_reinsert_cases
