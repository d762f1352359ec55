// Registry-wide builder checks: every registered builder, on hand-made,
// pathological, default and procedural scenes, must pass check_tree, and give the same
// tree bytes for 1, 2 and 8 threads and on repeated runs. A new builder joins these by
// registering itself; builder-specific checks (SAH ordering, parameter errors, spatial
// splits) follow. Timings are benchmarks, never tests: the "[.bench]" case is hidden.
#include <catch2/catch.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <random>

#include "builders/builder.hpp"
#include "builders/embree.hpp"
#include "core/check_tree.hpp"
#include "core/error.hpp"
#include "core/executor.hpp"
#include "core/tree_io.hpp"
#include "datasets/robustness.hpp"
#include "datasets/scenes.hpp"
#include "metrics/epo.hpp"
#include "metrics/sah.hpp"
#include "metrics/tree_stats.hpp"
#include "traversal/rays.hpp"
#include "traversal/reference.hpp"
#include "traversal/traverse.hpp"
#include "test_trees.hpp"

// Each test file's names live in a namespace of their own, so that the files can be
// compiled together (tests/CMakeLists.txt: a unity build).
namespace test_builders_cases {

using namespace bvhlab;

namespace {

Scene make_scene(const std::string& name, std::vector<Triangle> tris) {
  Scene s;
  s.name = name;
  s.triangles = std::move(tris);
  s.classify();
  return s;
}

Triangle tri(Vec3 a, Vec3 b, Vec3 c) { return Triangle{a, b, c}; }

Scene random_triangles(uint32_t n, uint32_t seed, float size = 0.02f, float scale = 1.f) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(0.f, 1.f), d(-size, size);
  std::vector<Triangle> t;
  for (uint32_t i = 0; i < n; ++i) {
    const Vec3 c{u(rng), u(rng), u(rng)};
    t.push_back(tri((c + Vec3{d(rng), d(rng), d(rng)}) * scale, (c + Vec3{d(rng), d(rng), d(rng)}) * scale,
                    (c + Vec3{d(rng), d(rng), d(rng)}) * scale));
  }
  return make_scene("test:random" + std::to_string(n), std::move(t));
}

// A triangulated height field: a regular mesh, many equal-sized neighbours.
Scene grid_mesh(int n) {
  std::vector<Triangle> t;
  auto h = [](int i, int j) { return 0.1f * std::sin(0.3f * i) * std::cos(0.2f * j); };
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      const Vec3 a{float(i), h(i, j), float(j)}, b{float(i + 1), h(i + 1, j), float(j)};
      const Vec3 c{float(i), h(i, j + 1), float(j + 1)}, d{float(i + 1), h(i + 1, j + 1), float(j + 1)};
      t.push_back(tri(a, b, c));
      t.push_back(tri(b, d, c));
    }
  return make_scene("test:grid" + std::to_string(n), std::move(t));
}

Scene identical_triangles(uint32_t n) {
  return make_scene("test:identical" + std::to_string(n),
                    std::vector<Triangle>(n, tri({0.1f, 0.2f, 0.3f}, {1.f, 0.2f, 0.3f}, {0.1f, 1.5f, 0.7f})));
}

// Box centres all at the origin, sizes from tiny to large.
Scene coincident_centroids(uint32_t n) {
  std::vector<Triangle> t;
  for (uint32_t i = 0; i < n; ++i) {
    const float s = 1e-3f * float(1 + (i * 7919u) % n);
    t.push_back(tri({-s, -s, -s}, {s, -s, s}, {0.f, s, 0.f}));
  }
  return make_scene("test:coincident" + std::to_string(n), std::move(t));
}

// Long thin slivers across the unit cube: where spatial splits pay.
Scene slivers(uint32_t n, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(0.f, 1.f);
  std::vector<Triangle> t;
  for (uint32_t i = 0; i < n; ++i) {
    const Vec3 a{u(rng), u(rng), u(rng)}, b{u(rng), u(rng), u(rng)};
    t.push_back(tri(a, b, b + Vec3{0.01f, 0.01f, 0.f}));
  }
  return make_scene("test:slivers", std::move(t));
}

// Some non-finite triangles, which every builder must leave out.
Scene with_excluded() {
  Scene s = random_triangles(500, 3);
  const float nan = std::numeric_limits<float>::quiet_NaN(), inf = std::numeric_limits<float>::infinity();
  for (uint32_t i = 0; i < s.triangles.size(); i += 37) s.triangles[i].v1.y = (i % 2) ? nan : inf;
  s.name = "test:excluded";
  s.classify();
  return s;
}

std::vector<Scene> hand_scenes() {
  std::vector<Scene> v;
  v.push_back(make_scene("test:empty", {}));
  v.push_back(make_scene("test:one", {tri({0, 0, 0}, {1, 0, 0}, {0, 1, 0})}));
  v.push_back(make_scene("test:two", {tri({0, 0, 0}, {1, 0, 0}, {0, 1, 0}), tri({2, 0, 0}, {3, 0, 0}, {2, 1, 0})}));
  v.push_back(make_scene("test:three", {tri({0, 0, 0}, {1, 0, 0}, {0, 1, 0}), tri({0, 0, 0}, {1, 0, 0}, {0, 1, 0}),
                                        tri({5, 5, 5}, {5, 5, 5}, {5, 5, 5})}));  // a duplicate and a point
  v.push_back(identical_triangles(1000));
  v.push_back(coincident_centroids(1000));
  v.push_back(random_triangles(10000, 1));
  v.push_back(random_triangles(2000, 2, 0.02f, 1e15f));  // far from 1: relative epsilons only
  v.push_back(random_triangles(2000, 4, 0.02f, 1e-15f));
  v.push_back(grid_mesh(70));
  v.push_back(slivers(2000, 5));
  v.push_back(with_excluded());
  return v;
}

Tree build(const std::string& pipeline, const Scene& scene, unsigned threads) {
  const Pipeline p = Pipeline::parse(pipeline);
  Executor exec(threads, /*keep_arena_size=*/true);  // 8 on 2 cores still splits work 8 ways
  return p.run(scene, make_build_input(scene), exec);
}

uint32_t max_leaf_of(const std::string& pipeline) { return Pipeline::parse(pipeline).common().max_leaf_size; }

std::string first_lines(const std::vector<std::string>& v, size_t k = 5) {
  std::string s;
  for (size_t i = 0; i < v.size() && i < k; ++i) s += v[i] + "\n";
  return s;
}

void require_valid(const std::string& pipeline, const Scene& scene, unsigned threads = 2) {
  INFO("pipeline " << pipeline << " on " << scene.name << " (" << scene.triangle_count() << " triangles)");
  const Tree t = build(pipeline, scene, threads);
  const auto v = check_tree(t, scene, max_leaf_of(pipeline));
  INFO(first_lines(v));
  REQUIRE(v.empty());
  if (scene.included_count() == 0) REQUIRE(t.nodes.empty());
  else REQUIRE(!t.nodes.empty());
}

// Embree's own determinism is not ours to promise; see the determinism test below.
bool is_reference_builder(const std::string& pipeline) { return Pipeline::parse(pipeline).builder().props.reference; }

}  // namespace

TEST_CASE("every builder is registered with a summary and documented keys", "[builders]") {
  const auto names = Registry::instance().builder_names();
  for (const char* expected : {"median", "sweep_sah", "binned_sah", "embree_low", "embree_medium", "embree_high"})
    CHECK(std::find(names.begin(), names.end(), expected) != names.end());
  for (const auto& e : Registry::instance().entries()) {
    INFO(e.name);
    CHECK(!e.summary.empty());
    for (const auto& p : e.params) {
      CHECK(!p.range_text().empty());
      CHECK(!p.help.empty());
      CHECK(!p.default_text.empty());
    }
  }
}

TEST_CASE("every builder gives valid trees on hand-made and pathological scenes", "[builders]") {
  const auto scenes = hand_scenes();
  for (const auto& name : test::every_builder_variant())
    for (const Scene& s : scenes) require_valid(name, s);
}

TEST_CASE("builder options give valid trees", "[builders]") {
  const std::vector<std::string> pipelines = {
      "median:mode=spatial",         "median:max_leaf_size=1",
      "sweep_sah:max_leaf_size=1",   "sweep_sah:min_leaf_size=4,max_leaf_size=4",
      "sweep_sah:ct=0",              "binned_sah:bins=4",
      "binned_sah:bins=256",         "binned_sah:max_leaf_size=2,min_leaf_size=2",
      "binned_sah:ct=100",           "binned_sah:max_leaf_size=255",
      "embree_medium:max_leaf_size=1", "embree_high:max_leaf_size=32,min_leaf_size=4",
      "embree_low:max_leaf_size=3",
  };
  const auto scenes = hand_scenes();
  for (const auto& p : pipelines)
    for (const Scene& s : scenes) require_valid(p, s);
}

TEST_CASE("every builder terminates on coincident centroids", "[builders]") {
  const Scene same = identical_triangles(100000);
  const Scene centred = coincident_centroids(20000);
  const std::vector<std::pair<const Scene*, std::string>> cases = {
      {&same, ""}, {&same, "max_leaf_size=1"}, {&centred, ""}, {&centred, "max_leaf_size=1"}};
  const std::vector<std::string> builders = test::every_builder_variant();
  for (size_t b = 0; b < builders.size(); ++b)
    for (const auto& [s, keys] : test::sampled(cases, b)) require_valid(test::with_keys(builders[b], keys), *s);
}

TEST_CASE("every builder is deterministic across thread counts and runs", "[builders]") {
  const std::vector<Scene> scenes = [] {
    std::vector<Scene> v;
    v.push_back(random_triangles(120000, 11));  // large enough for parallel binning and subtree tasks
    v.push_back(grid_mesh(150));
    v.push_back(slivers(20000, 12));
    v.push_back(load_scene("cgal:bunny00", true));
    return v;
  }();
  const std::vector<unsigned> counts = test::kSanitized ? std::vector<unsigned>{2u, 8u} : std::vector<unsigned>{1u, 2u, 8u, 2u};
  const std::vector<std::string> builders = test::every_builder_variant();
  for (size_t b = 0; b < builders.size(); ++b) {
    const std::string& name = builders[b];
    bool reference_differs = false;
    // Under the sanitizers builder b meets scene b mod 4 only (test_trees.hpp).
    for (size_t k : test::sampled(std::vector<size_t>{0, 1, 2, 3}, b)) {
      const Scene& s = scenes[k];
      INFO(name << " on " << s.name);
      const uint64_t h = scene_hash(s);
      const std::string one = encode_tree(build(name, s, 1), s.triangle_count(), h);
      for (unsigned threads : counts) {
        INFO(threads << " threads");
        const bool same = encode_tree(build(name, s, threads), s.triangle_count(), h) == one;
        if (is_reference_builder(name)) reference_differs |= !same;
        else CHECK(same);
      }
    }
    if (reference_differs)
      WARN(name << ": Embree's build differs between thread counts or runs; a reference builder, not held to "
                   "bvhlab's determinism rule");
  }
}

TEST_CASE("every builder gives valid trees on the default scenes", "[builders]") {
  const std::vector<std::string> names = default_scenes();
  std::vector<Scene> scenes;
  for (const auto& scene_name : names) scenes.push_back(load_scene(scene_name, true));
  const std::vector<std::string> builders = test::every_builder_variant();
  std::vector<size_t> index(scenes.size());
  for (size_t k = 0; k < index.size(); ++k) index[k] = k;
  for (size_t b = 0; b < builders.size(); ++b)
    for (size_t k : test::sampled(index, b)) require_valid(builders[b], scenes[k]);
}

TEST_CASE("every builder gives valid trees on the procedural scenes", "[builders]") {
  for (const auto& d : builtin_scenes()) {
    if (d.name.rfind("proc:", 0) != 0) continue;
    const Scene s = load_scene(d.name, true);
    for (const auto& name : test::every_builder_variant()) require_valid(name, s);
  }
}

TEST_CASE("every builder gives a valid tree for a million triangles (150,000 under the sanitizers)",
          "[builders][heavy]") {
#ifdef BVHLAB_SANITIZED
  // The sanitizers look for memory errors, which follow the code paths taken: at 150,000
  // the root and both its children bin in parallel (binned_sah's kParallelBinMin, 2^16),
  // as at 10^6.
  const Scene s = load_scene("proc:random:n=150000", true);
#else
  const Scene s = load_scene("proc:random:n=1000000", true);
#endif
  for (const auto& name : Registry::instance().builder_names()) require_valid(name, s);
}

TEST_CASE("presplit: any builder takes it; fragments within the budget, marked as spatial splits, the same tree "
          "at presplit=0, the stage's part reported, EPO lower on slivers",
          "[builders][presplit]") {
  const Scene s = slivers(4000, 21);
  const uint32_t n = s.included_count();
  for (const std::string& b : Registry::instance().builder_names()) {
    INFO(b);
    const Tree plain = build(b, s, 2);
    const Tree split = build(b + ":presplit=0.5", s, 2);
    CHECK(check_tree(split, s).empty());
    CHECK(split.spatial_splits);
    CHECK(split.refs.size() > n);
    if (!plain.spatial_splits) CHECK(split.refs.size() <= n + n / 2);  // a leaf per reference: the budget
    if (!is_reference_builder(b)) {
      const uint64_t h = scene_hash(s);
      CHECK(encode_tree(build(b + ":presplit=0", s, 2), s.triangle_count(), h) ==
            encode_tree(plain, s.triangle_count(), h));
    }
  }
  // The cut long triangles shrink the boxes that overlap them: EPO falls for a top-down
  // and a bottom-up builder.
  for (const char* b : {"binned_sah", "ploc"}) {
    INFO(b);
    CHECK(epo_cost(build(std::string(b) + ":presplit=0.5", s, 2), s).cost < 0.8 * epo_cost(build(b, s, 2), s).cost);
  }
  // The split is timed as a part of the builder's stage.
  const Pipeline p = Pipeline::parse("binned_sah:presplit=0.3+treelet");
  Executor exec(2);
  std::vector<StageTime> times;
  p.run(s, make_build_input(s), exec, nullptr, &times);
  REQUIRE(times.size() == 2);
  REQUIRE(times[0].parts.size() == 1);
  CHECK(times[0].parts[0].first == "presplit");
  CHECK(p.resolved_config()["presplit"] == Approx(0.3));
  CHECK_THROWS_WITH(Pipeline::parse("binned_sah:presplit=1.5"), Catch::Contains("presplit"));
}

TEST_CASE("SAH ordering: sweep <= binned(256) + 1% and both well below median", "[builders]") {
  for (const auto& scene_name : default_scenes()) {
    const Scene s = load_scene(scene_name, true);
    const double sweep = sah_cost(build("sweep_sah", s, 2)).cost;
    const double binned = sah_cost(build("binned_sah:bins=256", s, 2)).cost;
    const double median = sah_cost(build("median", s, 2)).cost;
    INFO(scene_name << ": sweep " << sweep << ", binned(256) " << binned << ", median " << median);
    CHECK(sweep <= binned * 1.01);
    CHECK(sweep < 0.9 * median);
    CHECK(binned < 0.9 * median);
  }
}

TEST_CASE("embree_high splits long triangles and still covers them", "[builders]") {
  const Scene s = slivers(5000, 21);
  const Tree high = build("embree_high", s, 2);
  CHECK(high.spatial_splits);
  CHECK(high.refs.size() > s.triangle_count());
  const auto v = check_tree(high, s, 8);
  INFO(first_lines(v));
  CHECK(v.empty());
  CHECK(sah_cost(high).cost < sah_cost(build("embree_medium", s, 2)).cost);
  // Without splits nothing is duplicated and the flag stays off.
  CHECK(!build("embree_medium", s, 2).spatial_splits);
}

TEST_CASE("builder parameters are validated with messages naming key and range", "[builders]") {
  auto message_of = [](const std::string& pipeline) -> std::string {
    try {
      Pipeline::parse(pipeline);
    } catch (const InputError& e) {
      return e.what();
    }
    return "";
  };
  auto contains = [](const std::string& s, const std::string& what) { return s.find(what) != std::string::npos; };
  const std::string unknown = message_of("no_such_builder");
  CHECK(contains(unknown, "unknown builder 'no_such_builder'"));
  CHECK(contains(unknown, "binned_sah"));
  const std::string key = message_of("binned_sah:binz=16");
  CHECK(contains(key, "unknown key 'binz'"));
  CHECK(contains(key, "bins"));
  for (const char* bad : {"binned_sah:bins=3", "binned_sah:bins=257", "binned_sah:bins=x"}) {
    const std::string m = message_of(bad);
    INFO(bad << " -> " << m);
    CHECK(contains(m, "bins="));
    CHECK(contains(m, "4..256"));
  }
  CHECK(contains(message_of("median:mode=middle"), "object|spatial"));
  CHECK(contains(message_of("sweep_sah:bins=16"), "unknown key 'bins'"));
  CHECK(contains(message_of("embree_medium:max_leaf_size=33"), "1..32"));
  CHECK(contains(message_of("binned_sah:max_leaf_size=4,min_leaf_size=5"), "min_leaf_size"));
  CHECK_NOTHROW(Pipeline::parse("binned_sah:bins=4"));
  CHECK_NOTHROW(Pipeline::parse("binned_sah:bins=256"));
  // One rule for the text, wherever it comes from: no spaces, no ':' with nothing after
  // it, an integer key takes digits only, and each message says what is wrong.
  const std::pair<const char*, const char*> rules[] = {
      {"binned_sah ", "spaces are not allowed"},
      {"binned_sah:bins=8, ct=1", "spaces are not allowed"},
      {"binned_sah:", "'binned_sah:' has no parameters after its ':'"},
      {"lbvh+treelet:", "'treelet:' has no parameters after its ':'"},
      {"binned_sah+", "empty stage"},
      {"binned_sah:bins=32.0", "bins=32.0 is not an integer; expected an integer in 4..256"},
      {"binned_sah:bins=3e1", "bins=3e1 is not an integer"},
      {"binned_sah:bins=3", "bins=3 is out of range; expected an integer in 4..256"},
      {"sbvh:alpha=1e-400", "alpha=1e-400 is beyond what a double holds; expected a number in 0..1"},
      {"sbvh:alpha=one", "alpha=one is not a number"},
  };
  for (const auto& [bad, what] : rules) {
    INFO(bad);
    CHECK_THAT(message_of(bad), Catch::Contains(what));
  }
  CHECK(Pipeline::parse("binned_sah:bins=32").resolved_config()["bins"] == 32);
  CHECK_NOTHROW(Pipeline::parse("sbvh:alpha=1e-5"));
}

// Build times side by side: `bvhlab_tests "[.bench]"`, BVHLAB_BENCH_SCENE and
// BVHLAB_BENCH_THREADS override the scene and thread count. Not run by ctest.
TEST_CASE("benchmark: binned_sah against embree_medium", "[.bench]") {
  const char* env_scene = std::getenv("BVHLAB_BENCH_SCENE");
  const char* env_threads = std::getenv("BVHLAB_BENCH_THREADS");
  const std::string scene_name = env_scene ? env_scene : "cgal:refined_elephant@subdiv=2";
  const unsigned threads = env_threads ? unsigned(std::atoi(env_threads)) : 2u;
  const Scene s = load_scene(scene_name, true);
  const BuildInput in = make_build_input(s);
  Executor exec(threads);
  std::printf("scene %s, %u triangles, %u threads\n", scene_name.c_str(), s.triangle_count(), threads);
  for (const char* pipeline : {"embree_medium", "binned_sah", "binned_sah:bins=32", "embree_low", "sweep_sah"}) {
    const Pipeline p = Pipeline::parse(pipeline);
    std::vector<double> ms;
    Tree t = p.run(s, in, exec);  // warm-up
    for (int r = 0; r < 5; ++r) {
      const auto t0 = std::chrono::steady_clock::now();
      t = p.run(s, in, exec);
      ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
    }
    std::sort(ms.begin(), ms.end());
    std::printf("%-22s median %8.1f ms  min %8.1f  max %8.1f  SAH %.2f  nodes %zu\n", pipeline, ms[2], ms[0], ms[4],
                sah_cost(t).cost, t.nodes.size());
  }
}

// lbvh:split (Karras & Aila 2013's triangle splitting) is a builder option, so the
// registry-wide tests above run lbvh without it; this holds it to the same rules.
TEST_CASE("lbvh:split: valid and covering, within its budget, deterministic, same hits", "[builders][split]") {
  std::vector<Scene> scenes;
  for (const CorpusScene& c : robustness_corpus()) scenes.push_back(load_scene(c.scene, true));
  scenes.push_back(slivers(3000, 31));
  scenes.push_back(load_scene("cgal:bunny00", true));
  const std::vector<std::string> split_pipelines = {"lbvh:split=0.3", "lbvh:split=1,collapse=none",
                                                    "lbvh:split=0.3+treelet"};
  for (size_t k = 0; k < scenes.size(); ++k) {
    const Scene& s = scenes[k];
    // Under the sanitizers scene k meets pipeline k mod 3 only (test_trees.hpp).
    for (const std::string& p : test::sampled(split_pipelines, k)) {
      INFO(p << " on " << s.name << " (" << s.included_count() << " included triangles)");
      const Tree t = build(p, s, 2);
      const auto v = check_tree(t, s, max_leaf_of(p));
      INFO(first_lines(v));
      REQUIRE(v.empty());
      const double budget = p.find("split=1") != std::string::npos ? 1.0 : 0.3;
      CHECK(t.refs.size() >= s.included_count());
      CHECK(t.refs.size() <= s.included_count() + uint64_t(budget * s.included_count()));
      CHECK(t.spatial_splits == (t.refs.size() > s.included_count()));
      const uint64_t h = scene_hash(s);
      const std::string one = encode_tree(t, s.triangle_count(), h);
      for (unsigned threads : {1u, 8u}) CHECK(encode_tree(build(p, s, threads), s.triangle_count(), h) == one);
      if (s.included_count() == 0 || s.included_count() > 20000) continue;
      // The fragments' boxes must not lose a hit: the traversal equals brute force.
      RaySetOptions ro;
      ro.width = ro.height = 32;
      const Traverser trav(t, s);
      Executor exec(2);
      for (const RaySet& rs : {make_primary(s.bounds(), ro), make_random(s.bounds(), ro)}) {
        std::vector<Hit> hits(rs.rays.size());
        trav.trace(rs.rays, rs.query, hits);
        const std::vector<Hit> ref = brute_force(s, rs.rays, rs.query, exec);
        CHECK(compare_hits(hits, ref, rs.query, "brute_force").fraction == 1.0);
      }
    }
  }
  // Where boxes are much larger than their triangles, splitting pays.
  const Scene sl = slivers(20000, 32);
  CHECK(build("lbvh:split=0.3", sl, 2).refs.size() > sl.included_count());
  CHECK(sah_cost(build("lbvh:split=0.3", sl, 2)).cost < sah_cost(build("lbvh", sl, 2)).cost);
}

TEST_CASE("coordinates near the float limit: ours build and cover, Embree's refuse clearly", "[builders][split]") {
  // 1e38: eight times a coordinate overflows float (check_tree's samples are in double),
  // and Embree's binned builders abort beyond ~1e37, so bvhlab refuses them there.
  const Scene s = load_scene("proc:sphere:n=3@scale=1e38", true);
  for (const std::string p : {"binned_sah", "lbvh", "lbvh:split=1", "lbvh:split=0.3+treelet", "median"}) {
    INFO(p);
    const Tree t = build(p, s, 2);
    const auto v = check_tree(t, s, max_leaf_of(p));
    INFO(first_lines(v));
    CHECK(v.empty());
  }
  for (const std::string p : {"embree_low", "embree_medium", "embree_high"}) {
    INFO(p);
    try {
      build(p, s, 2);
      FAIL("no InputError");
    } catch (const InputError& e) {
      CHECK_THAT(e.what(), Catch::Contains(p) && Catch::Contains("1.844e18"));
    }
  }
  CHECK_NOTHROW(build("embree_medium", load_scene("proc:sphere:n=3@scale=1e18", true), 2));
}

TEST_CASE("Embree's tree is converted in parallel to the bytes of the serial depth-first walk", "[builders][embree]") {
  // The same Embree build converted both ways (Embree's own build need not repeat).
  std::vector<Scene> scenes = hand_scenes();
  scenes.push_back(load_scene("proc:deep", true));
  scenes.push_back(load_scene("proc:flat", true));  // zero coordinates: leaf boxes summed again in sorted order
  scenes.push_back(load_scene("proc:teapot_in_stadium", true));
  for (const auto& name : default_scenes()) scenes.push_back(load_scene(name, true));
  // More scenes from outside the project (the architectural ones), ':'-separated.
  if (const char* extra = std::getenv("BVHLAB_EXTRA_SCENES")) {
    std::string list = extra;
    for (size_t b = 0, e; b < list.size(); b = e + 1) {
      e = list.find(':', b);
      if (e == std::string::npos) e = list.size();
      if (e > b) scenes.push_back(load_scene(list.substr(b, e - b), true));
    }
  }
  const std::vector<EmbreeQuality> qualities = {EmbreeQuality::Low, EmbreeQuality::Medium, EmbreeQuality::High};
  for (size_t k = 0; k < scenes.size(); ++k) {
    const Scene& s = scenes[k];
    const BuildInput in = make_build_input(s);
    // Under the sanitizers scene k meets quality k mod 3 and thread count k mod 2 only.
    for (const EmbreeQuality q : test::sampled(qualities, k)) {
      for (unsigned threads : test::sampled(std::vector<unsigned>{1u, 2u}, k)) {
        INFO(s.name << " embree_" << to_string(q) << " threads " << threads);
        Executor exec(threads);
        StageTime time;
        EmbreeConfig cfg;
        cfg.quality = q;
        Tree serial;
        const Tree parallel = build_embree(in, cfg, exec, &time, &serial);
        const CommonConfig common = cfg.common;
        REQUIRE(encode_tree(parallel, s.triangle_count(), 0) == encode_tree(serial, s.triangle_count(), 0));
        REQUIRE(check_tree(parallel, s, common.max_leaf_size).empty());
        if (s.included_count() == 0) continue;
        // The parts: Embree's call apart from our own work, each timed.
        REQUIRE(time.parts.size() == 3);
        CHECK(time.parts[0].first == "prepare");
        CHECK(time.parts[1].first == kEmbreeCallPart);
        CHECK(time.parts[2].first == "convert");
        for (const auto& [part, ms] : time.parts) CHECK(ms > 0.0);
      }
    }
  }
}

TEST_CASE("embree_low builds trees deeper than Embree's default depth limit", "[builders][embree]") {
  // proc:deep spends 30 Morton levels on its path to a cluster of 20000 triangles, which
  // then needs 12 more: rtcDefaultBuildArguments()'s maxDepth of 32 fails there with
  // "depth limit reached" (checked when the limit was added).
  const Scene s = load_scene("proc:deep", true);
  for (const char* name : {"embree_low", "embree_medium", "embree_high", "lbvh"}) {
    INFO(name);
    const Tree t = build(name, s, 2);
    REQUIRE(check_tree(t, s, max_leaf_of(name)).empty());
    if (std::string(name) == "embree_low") CHECK(tree_stats(t).max_depth > 32);
  }
}

}  // namespace test_builders_cases
