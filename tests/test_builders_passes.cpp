// Specifics of lbvh, treelet and refit (the registry-wide validity and determinism
// checks over many scenes live in test_builders.cpp): Morton codes and the radix sort
// against naive references, duplicate codes, the treelet pass never raising the SAH,
// and refit against a from-scratch box recomputation.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <random>

#include "builders/builder.hpp"
#include "builders/refit.hpp"
#include "builders/treelet.hpp"
#include "builders/detail/morton.hpp"
#include "builders/detail/radix_sort.hpp"
#include "core/error.hpp"
#include "core/tree_io.hpp"
#include "datasets/scenes.hpp"
#include "metrics/sah.hpp"
#include "test_trees.hpp"

// Each test file's names live in a namespace of their own, so that the files can be
// compiled together (tests/CMakeLists.txt: a unity build).
namespace test_builders_passes_cases {

using namespace bvhlab;

namespace {

Scene random_soup(uint32_t n, uint32_t seed, float size = 0.02f) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(0.f, 1.f), d(-size, size);
  Scene s;
  s.name = "test:soup";
  for (uint32_t i = 0; i < n; ++i) {
    const Vec3 c{u(rng), u(rng) * 0.5f, u(rng) * 2.f};
    s.triangles.push_back({c + Vec3{d(rng), d(rng), d(rng)}, c + Vec3{d(rng), d(rng), d(rng)}, c + Vec3{d(rng), d(rng), d(rng)}});
  }
  s.classify();
  return s;
}

// A closed bumpy sphere (lat/long grid), the shape of a scanned mesh: clustered,
// coherent, with triangles of varying size. `phase` deforms it for refit tests
// while keeping the triangle count and order.
Scene bumpy_sphere(uint32_t rings, uint32_t segments, float phase = 0.f) {
  auto vertex = [&](uint32_t i, uint32_t j) {
    const float th = 3.14159265f * float(i) / float(rings), ph = 6.2831853f * float(j % segments) / float(segments);
    const float r = 1.f + 0.15f * std::sin(5.f * th + phase) * std::cos(3.f * ph + 2.f * phase);
    return Vec3{r * std::sin(th) * std::cos(ph), r * std::cos(th) * (1.f + 0.3f * phase), r * std::sin(th) * std::sin(ph)};
  };
  Scene s;
  s.name = "test:sphere";
  for (uint32_t i = 0; i < rings; ++i)
    for (uint32_t j = 0; j < segments; ++j) {
      s.triangles.push_back({vertex(i, j), vertex(i + 1, j), vertex(i + 1, j + 1)});
      s.triangles.push_back({vertex(i, j), vertex(i + 1, j + 1), vertex(i, j + 1)});
    }
  s.classify();
  return s;
}

// Real meshes: a mesh that fails to load fails the tests that use it (no stand-in,
// which would let them pass without testing what they name).
const std::vector<Scene>& real_meshes() {
  static const std::vector<Scene> meshes = [] {
    std::vector<Scene> v;
    for (const char* name : {"cgal:bunny00", "cgal:armadillo", "cgal:fandisk"}) v.push_back(load_scene(name, true));
    return v;
  }();
  return meshes;
}

Tree build(const std::string& pipeline, const Scene& scene, unsigned threads = 2, const Scene* refit_to = nullptr) {
  Executor exec(threads, /*keep_arena_size=*/true);
  const BuildInput in = make_build_input(scene);
  return Pipeline::parse(pipeline).run(scene, in, exec, refit_to);
}

std::string bytes(const Tree& t, const Scene& s) { return encode_tree(t, s.triangle_count(), 0); }

void require_valid(const Tree& t, const Scene& s, uint32_t max_leaf = 8) {
  const auto errors = check_tree(t, s, max_leaf);
  INFO((errors.empty() ? std::string() : errors.front()));
  REQUIRE(errors.empty());
}

uint32_t max_depth(const Tree& t) {
  uint32_t deepest = 0;
  std::vector<std::pair<uint32_t, uint32_t>> stack{{0u, 0u}};
  while (!stack.empty() && !t.nodes.empty()) {
    const auto [i, d] = stack.back();
    stack.pop_back();
    deepest = std::max(deepest, d);
    if (!t.nodes[i].is_leaf()) {
      stack.push_back({t.nodes[i].first, d + 1});
      stack.push_back({t.nodes[i].first + 1, d + 1});
    }
  }
  return deepest;
}

double sah(const Tree& t) { return sah_cost(t).cost; }

}  // namespace

TEST_CASE("Morton codes interleave the quantized axes from the top", "[builders][lbvh]") {
  auto naive = [](uint64_t x, uint64_t y, uint64_t z, int bits) {
    uint64_t c = 0;
    for (int b = bits - 1; b >= 0; --b) c = (c << 3) | (((x >> b) & 1) << 2) | (((y >> b) & 1) << 1) | ((z >> b) & 1);
    return c;
  };
  std::mt19937_64 rng(3);
  for (int i = 0; i < 1000; ++i) {
    const uint64_t x = rng() & 0x1fffff, y = rng() & 0x1fffff, z = rng() & 0x1fffff;
    REQUIRE(((detail::spread_bits_21(x) << 2) | (detail::spread_bits_21(y) << 1) | detail::spread_bits_21(z)) ==
            naive(x, y, z, 21));
    const uint32_t a = x & 0x3ff, b = y & 0x3ff, c = z & 0x3ff;
    REQUIRE(((uint64_t(detail::spread_bits_10(a)) << 2) | (detail::spread_bits_10(b) << 1) | detail::spread_bits_10(c)) ==
            naive(a, b, c, 10));
  }
  // Corners of the box map to the first and last cell; a flat axis maps to 0.
  const Aabb box{{0.f, 5.f, -1.f}, {2.f, 5.f, 1.f}};
  for (auto bits : {detail::MortonBits::k30, detail::MortonBits::k63}) {
    const detail::MortonGrid g(box, bits);
    const uint32_t k = uint32_t(bits) / 3;
    const uint64_t top = (uint64_t(1) << k) - 1;
    CHECK(g.code(box.min) == 0);
    CHECK(g.code(box.max) == naive(top, 0, top, k));
  }
}

TEST_CASE("radix sort equals std::stable_sort on the sorted bits", "[builders][lbvh]") {
  std::mt19937_64 rng(11);
  for (size_t n : {0, 1, 2, 100, 5000, 300000}) {
    for (auto [lo, hi] : {std::pair{0u, 63u}, std::pair{32u, 62u}, std::pair{0u, 64u}, std::pair{5u, 9u}}) {
      std::vector<uint64_t> keys(n);
      // Few distinct values in the sorted bits, so stability is actually exercised.
      for (auto& k : keys) k = (n > 1000 && rng() % 2) ? (rng() & 0xff00ff00ff00ff00ull) : rng();
      std::vector<uint32_t> vals(n);
      for (size_t i = 0; i < n; ++i) vals[i] = uint32_t(i);
      const uint64_t mask = (hi == 64 ? ~0ull : ((1ull << hi) - 1)) & ~((1ull << lo) - 1);
      std::vector<size_t> ref(n);
      for (size_t i = 0; i < n; ++i) ref[i] = i;
      std::stable_sort(ref.begin(), ref.end(), [&](size_t a, size_t b) { return (keys[a] & mask) < (keys[b] & mask); });

      std::vector<uint64_t> k1 = keys, k2 = keys;
      detail::radix_sort(k1.data(), n, lo, hi);
      detail::radix_sort(k2.data(), vals.data(), n, lo, hi);
      bool same = true;
      for (size_t i = 0; i < n; ++i) same = same && k1[i] == keys[ref[i]] && k2[i] == keys[ref[i]] && vals[i] == ref[i];
      INFO("n=" << n << " bits " << lo << ".." << hi);
      REQUIRE(same);
    }
  }
}

TEST_CASE("lbvh with 30- and 63-bit codes builds valid trees", "[builders][lbvh]") {
  std::vector<Scene> scenes = real_meshes();
  scenes.push_back(random_soup(20000, 1));
  scenes.push_back(bumpy_sphere(60, 90));
  for (const Scene& s : scenes) {
    for (const char* p : {"lbvh:bits=30", "lbvh:bits=63", "lbvh:collapse=none", "lbvh:bits=30,max_leaf_size=1",
                          "lbvh:max_leaf_size=4,min_leaf_size=2"}) {
      INFO(s.name << " " << p);
      const Tree t = build(p, s);
      const uint32_t max_leaf = std::string(p).find("max_leaf_size=1") != std::string::npos   ? 1
                                : std::string(p).find("max_leaf_size=4") != std::string::npos ? 4
                                                                                              : 8;
      require_valid(t, s, max_leaf);
      if (std::string(p) == "lbvh:collapse=none")
        for (const Node& n : t.nodes) REQUIRE(n.count <= 1);
    }
    // The SAH collapse is optimal over the topology, so it can only help.
    INFO(s.name);
    CHECK(sah(build("lbvh", s)) <= sah(build("lbvh:collapse=none", s)) * (1 + 1e-12));
  }
}

TEST_CASE("lbvh on identical triangles splits runs of equal codes at the middle", "[builders][lbvh]") {
  Scene s;
  s.name = "test:identical";
  s.triangles.assign(100000, Triangle{{0.f, 0.f, 0.f}, {1.f, 0.f, 0.f}, {0.f, 1.f, 0.f}});
  s.classify();
  for (const char* p : {"lbvh", "lbvh:bits=63", "lbvh:collapse=none"}) {
    INFO(p);
    const Tree t = build(p, s);
    require_valid(t, s);
    CHECK(max_depth(t) <= 17);  // ceil(log2(1e5)) = 17: balanced
  }
}

TEST_CASE("lbvh handles empty, tiny, flat and excluded inputs", "[builders][lbvh]") {
  Scene empty;
  CHECK(build("lbvh", empty).nodes.empty());

  Scene one;
  one.triangles.push_back({{0, 0, 0}, {1, 0, 0}, {0, 1, 0}});
  one.classify();
  const Tree t1 = build("lbvh", one);
  REQUIRE(t1.nodes.size() == 1);
  require_valid(t1, one);

  // A flat grid (z constant) and a line of triangles (two flat axes).
  Scene flat, line;
  for (int i = 0; i < 3000; ++i) {
    const float x = float(i % 60), y = float(i / 60);
    flat.triangles.push_back({{x, y, 0}, {x + 1, y, 0}, {x, y + 1, 0}});
    line.triangles.push_back({{float(i), 0, 0}, {float(i) + 1, 0, 0}, {float(i) + 0.5f, 0, 0}});
  }
  flat.classify();
  line.classify();
  require_valid(build("lbvh", flat), flat);
  require_valid(build("lbvh:bits=63", line), line);

  Scene with_nan = random_soup(1000, 5);
  with_nan.triangles[10].v1.x = std::nanf("");
  with_nan.triangles[500].v2.z = INFINITY;
  with_nan.classify();
  REQUIRE(with_nan.excluded.size() == 2);
  require_valid(build("lbvh", with_nan), with_nan);
  require_valid(build("lbvh+treelet", with_nan), with_nan);
}

TEST_CASE("lbvh is deterministic across thread counts", "[builders][lbvh]") {
  const Scene s = random_soup(60000, 9);
  for (const char* p : {"lbvh", "lbvh:bits=63"}) {
    const std::string one = bytes(build(p, s, 1), s);
    CHECK(bytes(build(p, s, 2), s) == one);
    CHECK(bytes(build(p, s, 8), s) == one);
  }
}

TEST_CASE("treelet never increases the SAH and lowers lbvh's", "[builders][treelet]") {
  std::vector<Scene> scenes = real_meshes();
  scenes.push_back(random_soup(5000, 2));
  const std::vector<std::string> morton = {"lbvh", "lbvh:collapse=none", "lbvh:bits=63"};
  const std::vector<std::string> builders = Registry::instance().builder_names();
  // Under the sanitizers scene k meets lbvh variant k mod 3 and builder k mod n only.
  for (size_t k = 0; k < scenes.size(); ++k) {
    const Scene& s = scenes[k];
    for (const std::string& p : test::sampled(morton, k)) {
      INFO(s.name << " " << p);
      const Tree before = build(p, s);
      const Tree after = build(std::string(p) + "+treelet", s);
      require_valid(after, s);
      CHECK(sah(after) < sah(before) * 0.99);  // a real gain, not rounding
    }
    // Every other builder registered at this point: never worse.
    for (const std::string& b : test::sampled(builders, k)) {
      INFO(s.name << " " << b);
      const Tree before = build(b, s);
      const Tree after = build(b + "+treelet", s);
      require_valid(after, s);
      CHECK(sah(after) <= sah(before));
    }
  }
}

TEST_CASE("treelet sizes 3 and 10, and a second pass, stay valid and never worse", "[builders][treelet]") {
  const Scene s = bumpy_sphere(50, 80);
  const double base = sah(build("lbvh", s));
  for (const char* p : {"lbvh+treelet:size=3", "lbvh+treelet:size=7", "lbvh+treelet:size=10"}) {
    INFO(p);
    const Tree t = build(p, s);
    require_valid(t, s);
    CHECK(sah(t) < base);
  }
  // The paper's schedule (gamma = size every round) visits a superset of the default's
  // treelet roots in each round after the first.
  const Tree fixed = build("lbvh+treelet:schedule=fixed", s);
  require_valid(fixed, s);
  CHECK(sah(fixed) < base);
  const Tree twice = build("lbvh+treelet+treelet:iterations=1", s);
  require_valid(twice, s);
  CHECK(sah(twice) <= sah(build("lbvh+treelet", s)));
  // iterations=0 only collapses: over single-triangle leaves that is already a gain.
  CHECK(sah(build("lbvh:collapse=none+treelet:iterations=0", s)) < sah(build("lbvh:collapse=none", s)));
  // Leaf bounds of the pipeline hold in the pass.
  require_valid(build("lbvh:max_leaf_size=2+treelet:size=5", s), s, 2);
  require_valid(build("lbvh:max_leaf_size=1+treelet", s), s, 1);
}

TEST_CASE("treelet is deterministic across thread counts", "[builders][treelet]") {
  const Scene s = random_soup(40000, 4);
  for (const char* p : {"lbvh+treelet", "lbvh:collapse=none+treelet:size=9,iterations=2",
                        "lbvh+treelet:schedule=fixed,iterations=2"}) {
    const std::string one = bytes(build(p, s, 1), s);
    CHECK(bytes(build(p, s, 2), s) == one);
    CHECK(bytes(build(p, s, 8), s) == one);
  }
}

namespace {

// The lbvh tree with every reference doubled and flag bit 0 set: a stand-in for a
// spatial-split tree (repeated references, leaf boxes from the builder).
Tree doubled_refs(const Tree& t) {
  Tree d = t;
  d.spatial_splits = true;
  d.refs.clear();
  for (Node& n : d.nodes) {
    if (!n.is_leaf()) continue;
    const uint32_t first = uint32_t(d.refs.size());
    for (int rep = 0; rep < 2; ++rep)
      for (uint32_t k = n.first; k < n.first + n.count; ++k) d.refs.push_back(t.refs[k]);
    n.first = first;
    n.count *= 2;
  }
  return d;
}

}  // namespace

TEST_CASE("treelet keeps the references of spatial-split trees", "[builders][treelet]") {
  const Scene s = bumpy_sphere(30, 40);
  const BuildInput in = make_build_input(s);
  Executor exec(2);
  const Tree base = doubled_refs(Pipeline::parse("lbvh:max_leaf_size=4").run(s, in, exec));
  require_valid(base, s, 8);
  Tree t = base;
  treelet_pass(t, CommonConfig{}, TreeletConfig{}, exec);  // max_leaf_size 8 (the default)
  REQUIRE(t.spatial_splits);
  require_valid(t, s, 8);
  CHECK(sah(t) <= sah(base));
  std::vector<uint32_t> a = base.refs, b = t.refs;
  std::sort(a.begin(), a.end());
  std::sort(b.begin(), b.end());
  CHECK(a == b);
}

namespace {

// From-scratch boxes for a fixed topology: leaves from their triangles, inner
// nodes as the union of the children, by plain recursion.
Aabb recompute(const Tree& t, const Scene& s, uint32_t i, std::vector<Aabb>& out) {
  const Node& n = t.nodes[i];
  Aabb b;
  if (n.is_leaf()) {
    for (uint32_t k = n.first; k < n.first + n.count; ++k) b.extend(s.triangles[t.refs[k]].bounds());
  } else {
    b = merge(recompute(t, s, n.first, out), recompute(t, s, n.first + 1, out));
  }
  return out[i] = b;
}

void require_refit_of(const Tree& refit, const Tree& original, const Scene& target) {
  REQUIRE(refit.nodes.size() == original.nodes.size());
  REQUIRE(refit.refs == original.refs);
  std::vector<Aabb> boxes(original.nodes.size());
  recompute(original, target, 0, boxes);
  for (size_t i = 0; i < boxes.size(); ++i) {
    INFO("node " << i);
    REQUIRE(refit.nodes[i].first == original.nodes[i].first);
    REQUIRE(refit.nodes[i].count == original.nodes[i].count);
    REQUIRE(refit.nodes[i].bounds == boxes[i]);
  }
}

}  // namespace

TEST_CASE("refit moves the tree to deformed vertices", "[builders][refit]") {
  const Scene a = bumpy_sphere(80, 120, 0.f);
  const Scene b = bumpy_sphere(80, 120, 0.7f);
  REQUIRE(a.triangle_count() == b.triangle_count());
  for (const char* p : {"lbvh+refit", "lbvh+treelet+refit", "lbvh:collapse=none+refit"}) {
    INFO(p);
    const std::string pre = std::string(p).substr(0, std::string(p).rfind("+refit"));
    const Tree original = build(pre, a);
    const Tree moved = build(p, a, 2, &b);
    require_valid(moved, b);
    require_refit_of(moved, original, b);
    CHECK(check_tree(original, b, 8).size() > 0);  // the deformation is real
    CHECK(bytes(build(p, a, 1, &b), b) == bytes(moved, b));
    CHECK(bytes(build(p, a, 8, &b), b) == bytes(moved, b));
  }
  // Refit to the same scene reproduces lbvh's own (tight) boxes.
  CHECK(bytes(build("lbvh+refit", a, 2, &a), a) == bytes(build("lbvh", a), a));
}

TEST_CASE("refit gives spatial-split leaves their full triangle boxes", "[builders][refit]") {
  const Scene a = bumpy_sphere(20, 30, 0.f), b = bumpy_sphere(20, 30, 1.1f);
  const Tree original = doubled_refs(build("lbvh:max_leaf_size=4", a));
  Tree t = original;
  const BuildInput in = make_build_input(b);
  Executor exec(2);
  refit_pass(t, b, exec);
  REQUIRE(t.spatial_splits);
  require_valid(t, b, 8);
  require_refit_of(t, original, b);
}

TEST_CASE("refit without a target scene is a usage error", "[builders][refit]") {
  const Scene a = bumpy_sphere(10, 10);
  CHECK_THROWS_AS(build("lbvh+refit", a), InputError);
  const Scene smaller = bumpy_sphere(5, 10);
  CHECK_THROWS_AS(build("lbvh+refit", a, 2, &smaller), InputError);
}

}  // namespace test_builders_passes_cases
