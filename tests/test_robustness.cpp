// Issue 6, stability and accuracy: the exact (CGAL) closest-hit check (its
// conventions, 100% agreement on the watertight-edge corpus, agreement reported on the
// default meshes and the robustness corpus, agree_with_exact in eval's JSON), `bvhlab
// stress` on a subset of the corpus, the child isolation stress relies on, and tree
// determinism at 10^6 triangles for every builder and pass.
#include <catch2/catch.hpp>

#include <signal.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <nlohmann/json.hpp>

#include "builders/builder.hpp"
#include "core/check_tree.hpp"
#include "core/executor.hpp"
#include "core/float_mode.hpp"
#include "core/tree_io.hpp"
#include "datasets/robustness.hpp"
#include "datasets/scenes.hpp"
#include "tools/stress.hpp"
#include "tests/cli_helpers.hpp"
#include "traversal/exact.hpp"
#include "traversal/rays.hpp"
#include "traversal/traverse.hpp"
#include "traversal/traverse_wide.hpp"
#include "test_trees.hpp"

// Each test file's names live in a namespace of their own, so that the files can be
// compiled together (tests/CMakeLists.txt: a unity build).
namespace test_robustness_cases {

using namespace bvhlab;
using bvhlab::test::run_cmd;
using bvhlab::test::scratch_dir;
using bvhlab::test::slurp;

namespace {

Scene scene_of(std::vector<Triangle> tris, const std::string& name = "test") {
  Scene s;
  s.name = name;
  s.triangles = std::move(tris);
  s.classify();
  return s;
}

Tree build(const std::string& pipeline, const Scene& scene, unsigned threads) {
  const Pipeline p = Pipeline::parse(pipeline);
  Executor exec(threads, /*keep_arena_size=*/true);  // 8 on 2 cores still splits work 8 ways
  // refit needs a scene to move the tree to: the same one (an identity refit), as stress does.
  return p.run(scene, make_build_input(scene), exec, p.needs_target_scene() ? &scene : nullptr);
}

Ray ray(Vec3 org, Vec3 dir, float tmax = std::numeric_limits<float>::infinity()) {
  Ray r;
  r.org = org;
  r.dir = dir;
  r.tmax = tmax;
  return r;
}

// An n x n grid of unit quads, two triangles each, scaled and moved, on the plane
// z = tilt_x * x + tilt_y * y. Every input is a small dyadic number, so each vertex
// is exactly the float it should be.
Scene grid(int n, float scale, Vec3 offset, float tilt_x = 0.f, float tilt_y = 0.f) {
  std::vector<Triangle> tris;
  auto v = [&](int i, int j) {
    const float x = float(i) * scale, y = float(j) * scale;
    return Vec3{x, y, tilt_x * x + tilt_y * y} + offset;
  };
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      tris.push_back({v(i, j), v(i + 1, j), v(i + 1, j + 1)});
      tris.push_back({v(i, j), v(i + 1, j + 1), v(i, j + 1)});
    }
  return scene_of(std::move(tris), "test:grid");
}

std::string describe(const ExactAgreement& a, std::span<const Ray> rays) {
  std::string s = std::to_string(a.rays - a.agreeing) + " of " + std::to_string(a.rays) + " disagree";
  for (size_t k = 0; k < a.disagreements.size() && k < 5; ++k) {
    const ExactDisagreement& d = a.disagreements[k];
    const Ray& r = rays[d.ray];
    char buf[256];
    std::snprintf(buf, sizeof buf, "\n  ray %llu org (%a %a %a) dir (%a %a %a): ours %d, exact %d",
                  (unsigned long long)d.ray, r.org.x, r.org.y, r.org.z, r.dir.x, r.dir.y, r.dir.z,
                  d.ours.hit() ? int(d.ours.tri) : -1, d.exact == kNoHit ? -1 : int(d.exact));
    s += buf;
  }
  return s;
}

std::vector<uint64_t> all_indices(size_t n) {
  std::vector<uint64_t> v(n);
  for (size_t i = 0; i < n; ++i) v[i] = i;
  return v;
}

}  // namespace

TEST_CASE("exact hits: conventions, ties, ray bounds", "[robustness][exact]") {
  const Triangle a{{0, 0, 0}, {1, 0, 0}, {1, 1, 0}}, b{{0, 0, 0}, {1, 1, 0}, {0, 1, 0}};
  const Triangle below{{-5, -5, -1}, {5, -5, -1}, {0, 5, -1}};
  const Scene s = scene_of({a, b, below});
  for (const Tree* filter : {static_cast<const Tree*>(nullptr)}) {
    // Through a's interior: a, and the triangle below is farther.
    ExactClosest e = exact_closest_hit(s, filter, ray({0.75f, 0.25f, 1}, {0, 0, -1}));
    CHECK(e.tri == 0);
    CHECK(e.tied == std::vector<uint32_t>{0});
    // Through the shared diagonal: an exact tie of a and b.
    e = exact_closest_hit(s, filter, ray({0.5f, 0.5f, 1}, {0, 0, -1}));
    CHECK(e.tied == std::vector<uint32_t>({0, 1}));
    // Through the shared vertex at the origin, from below: the far triangle first.
    e = exact_closest_hit(s, filter, ray({0, 0, -2}, {0, 0, 1}));
    CHECK(e.tri == 2);
    // Beside the quad: only the triangle below.
    e = exact_closest_hit(s, filter, ray({2, 0.25f, 1}, {0, 0, -1}));
    CHECK(e.tri == 2);
  }
  // tmax is exact: the hit at t = 1 is inside [0, 1], not inside [0, 1 - ulp].
  CHECK(exact_hits(s, 0, ray({0.75f, 0.25f, 1}, {0, 0, -1}, 1.f)));
  CHECK_FALSE(exact_hits(s, 0, ray({0.75f, 0.25f, 1}, {0, 0, -1}, std::nextafter(1.f, 0.f))));
  // tmin skips the near triangle.
  Ray r = ray({0.75f, 0.25f, 1}, {0, 0, -1});
  r.tmin = 1.5f;
  CHECK(exact_closest_hit(s, nullptr, r).tri == 2);
  // A ray in the triangle's plane, and behind the origin, never hit.
  CHECK_FALSE(exact_hits(s, 0, ray({-1, 0.25f, 0}, {1, 0, 0})));
  CHECK_FALSE(exact_hits(s, 0, ray({0.75f, 0.25f, 1}, {0, 0, 1})));
  // Zero-area triangles (a point, collinear vertices) never hit, even when the ray
  // passes exactly through them.
  const Scene degenerate = scene_of({{{1, 1, 0}, {1, 1, 0}, {1, 1, 0}}, {{0, 0, 0}, {1, 1, 0}, {2, 2, 0}}});
  CHECK_FALSE(exact_closest_hit(degenerate, nullptr, ray({1, 1, 1}, {0, 0, -1})).hit());
  // Excluded triangles and a zero direction: nothing.
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const Scene excl = scene_of({{{0, 0, 0}, {1, 0, 0}, {nan, 1, 0}}, a});
  CHECK(exact_closest_hit(excl, nullptr, ray({0.75f, 0.25f, 1}, {0, 0, -1})).tri == 1);
  CHECK_FALSE(exact_hits(excl, 0, ray({0.1f, 0.1f, 1}, {0, 0, -1})));
  CHECK_FALSE(exact_closest_hit(s, nullptr, ray({0.75f, 0.25f, 1}, {0, 0, 0})).hit());
}

TEST_CASE("exact agreement: a ray that starts on a triangle is counted apart", "[robustness][exact]") {
  // No ray set makes these any more (random origins leave a flat box's plane), so the
  // classification is checked on answers given by hand.
  const Triangle a{{0, 0, 0}, {1, 0, 0}, {1, 1, 0}};
  const Triangle below{{-5, -5, -1}, {5, -5, -1}, {0, 5, -1}};
  const Scene s = scene_of({a, below});
  const std::vector<Ray> rays{ray({0.75f, 0.25f, 0}, {0, 0, -1}), ray({0.75f, 0.25f, 1}, {0, 0, -1})};
  const ExactClosest on = exact_closest_hit(s, nullptr, rays[0]);
  CHECK(on.tri == 0);
  CHECK(on.at_tmin);
  CHECK_FALSE(exact_closest_hit(s, nullptr, rays[1]).at_tmin);
  // Both answered "the triangle below": wrong for both, but only the first ray starts
  // on the surface.
  Hit far;
  far.tri = 1;
  far.t = 1.f;
  const std::vector<Hit> ours{far, far};
  const std::vector<uint64_t> idx{0, 1};
  const ExactAgreement r = agree_with_exact(s, nullptr, rays, idx, ours, Query::ClosestHit);
  CHECK(r.rays == 2);
  CHECK(r.agreeing == 0);
  CHECK(r.starts_on_surface == 1);
  REQUIRE(r.disagreements.size() == 2);
  CHECK(r.disagreements[0].starts_on_surface);
  CHECK_FALSE(r.disagreements[1].starts_on_surface);
}

TEST_CASE("exact sample: evenly strided indices", "[robustness][exact]") {
  CHECK(exact_sample_indices(10, 256) == all_indices(10));
  CHECK(exact_sample_indices(0, 256).empty());
  const auto v = exact_sample_indices(65536, 256);
  REQUIRE(v.size() == 256);
  CHECK(v.front() == 0);
  CHECK(v[1] == 256);
  CHECK(v.back() == 65536 - 256);
  CHECK(exact_sample_indices(1000, 0).empty());
}

TEST_CASE("exact answers searched once give agree_with_exact's verdicts, disagreements and ties", "[robustness][exact]") {
  const Scene s = grid(4, 1.f, {0, 0, 0});
  std::vector<Ray> rays;
  for (int j = 0; j <= 17; ++j)  // quarter steps over and past the 4 x 4 grid: hits, ties on edges, misses
    for (int i = 0; i <= 17; ++i) rays.push_back(ray({float(i) * 0.25f, float(j) * 0.25f, 2.f}, {0.125f, -0.25f, -1.f}));
  const Tree t = bvhlab::test::median_tree(s, 2);
  const Traverser trav(t, s);
  std::vector<Hit> ours(rays.size());
  trav.trace(rays, Query::ClosestHit, ours);
  for (size_t k = 0; k < ours.size(); k += 3) ours[k].tri = ours[k].hit() ? (ours[k].tri + 5) % s.triangle_count() : 0;
  const std::vector<uint64_t> idx = all_indices(rays.size());
  for (const Tree* filter : {static_cast<const Tree*>(nullptr), &t}) {
    const ExactAgreement direct = agree_with_exact(s, filter, rays, idx, ours, Query::ClosestHit);
    const ExactAgreement given = agree_with_exact(exact_closest_hits(s, filter, rays, idx), idx, ours);
    CHECK(direct.agreeing < direct.rays);  // the wrong answers made above are found
    CHECK(direct.ties > 0);
    CHECK(given.rays == direct.rays);
    CHECK(given.agreeing == direct.agreeing);
    CHECK(given.fraction == direct.fraction);
    CHECK(given.ties == direct.ties);
    CHECK(given.starts_on_surface == direct.starts_on_surface);
    CHECK(given.sampled == direct.sampled);
    REQUIRE(given.disagreements.size() == direct.disagreements.size());
    for (size_t k = 0; k < given.disagreements.size(); ++k) {
      CHECK(given.disagreements[k].ray == direct.disagreements[k].ray);
      CHECK(given.disagreements[k].ours.tri == direct.disagreements[k].ours.tri);
      CHECK(given.disagreements[k].exact == direct.disagreements[k].exact);
      CHECK(given.disagreements[k].starts_on_surface == direct.disagreements[k].starts_on_surface);
    }
  }
}

TEST_CASE("watertight-edge corpus: the traversal agrees with the exact closest hit on every ray", "[robustness][exact]") {
  // Rays exactly through the shared vertices, edge midpoints and quad interiors of a
  // grid (quarter steps). Every number is dyadic with few bits, so target = org +
  // 3 * dir holds exactly: the rays pass exactly through edges and vertices, where
  // several triangles tie at the same exact distance. Any registered builder's tree.
  const int n = 8;
  struct Frame {
    float scale;
    Vec3 offset;
    float tilt_x, tilt_y;
  };
  const std::vector<Frame> frames{{1.f, {0, 0, 0}, 0, 0},          {0x1p-10f, {0, 0, 0}, 0, 0},
                                  {0x1p10f, {0, 0, 0}, 0, 0},      {1.f, {1000.f, -1000.f, 3.f}, 0, 0},
                                  {0x1p-8f, {0.5f, 0.25f, -7.f}, 0, 0}, {16.f, {0x1p20f, 0x1p20f, 0x1p20f}, 0, 0},
                                  {1.f, {0, 0, 0}, 0.25f, -0.5f},  {0.5f, {2, 3, 4}, -0.75f, 0.125f}};
  const std::vector<Vec3> dirs{{0, 0, -1}, {0, 0, 1}, {0.25f, 0.25f, -1}, {-0.5f, 0.125f, -1}, {1, 1, -1},
                               {0.375f, -0.875f, -0.25f}};
  std::vector<std::string> pipelines = Registry::instance().builder_names();
  pipelines.push_back("binned_sah+treelet");
  pipelines.push_back(test::presplit_pipelines()[0]);  // fragments' boxes must cover shared edges too
  uint64_t total = 0, ties = 0;
  for (const Frame& f : frames) {
    const Scene s = grid(n, f.scale, f.offset, f.tilt_x, f.tilt_y);
    std::vector<Ray> rays;
    for (int j = 1; j < 4 * n; ++j)
      for (int i = 1; i < 4 * n; ++i) {
        const float x = float(i) * 0.25f * f.scale, y = float(j) * 0.25f * f.scale;
        const Vec3 target = Vec3{x, y, f.tilt_x * x + f.tilt_y * y} + f.offset;
        for (Vec3 d : dirs) {
          const Vec3 dir = d * f.scale;
          rays.push_back(ray(target - dir * 3.f, dir));
          REQUIRE(rays.back().org + dir * 3.f == target);  // the premise: exact arithmetic
        }
      }
#ifdef BVHLAB_SANITIZED
    // Every fifth ray (a stride prime to the 6 directions): instrumented, the exact
    // arithmetic makes this test 7x slower.
    for (size_t k = 0; 5 * k < rays.size(); ++k) rays[k] = rays[5 * k];
    rays.resize((rays.size() + 4) / 5);
#endif
    const std::vector<uint64_t> idx = all_indices(rays.size());
    // The brute-force exact answers depend on the scene and rays alone: searched once
    // per frame, each tree's answers checked against them.
    const std::vector<ExactClosest> exact = exact_closest_hits(s, nullptr, rays, idx);
    for (size_t pi = 0; pi < pipelines.size(); ++pi) {
      const std::string& p = pipelines[pi];
      // Under the sanitizers pipeline i meets frame i mod n only (test_trees.hpp's rule),
      // a Morton, a top-down and a spatial-split tree every frame.
      const bool representative = p == "lbvh" || p == "binned_sah" || p == "sbvh";
      if (test::kSanitized && !representative && pi % frames.size() != size_t(&f - frames.data())) continue;
      INFO(p << ", scale " << f.scale << ", offset " << f.offset.x << ", tilt " << f.tilt_x);
      const Tree t = build(p, s, 2);
      REQUIRE(check_tree(t, s).empty());
      const Traverser trav(t, s);
      std::vector<Hit> closest(rays.size()), any(rays.size());
      trav.trace(rays, Query::ClosestHit, closest);
      trav.trace(rays, Query::AnyHit, any);
      // Candidates from brute force (independent of the tree) and from the tree.
      const ExactAgreement bf = agree_with_exact(exact, idx, closest);
      INFO(describe(bf, rays));
      CHECK(bf.agreeing == bf.rays);
      const ExactAgreement tf = agree_with_exact(s, &t, rays, idx, closest, Query::ClosestHit);
      CHECK(tf.agreeing == tf.rays);
      CHECK(tf.ties == bf.ties);
      const ExactAgreement ah = agree_with_exact(s, &t, rays, idx, any, Query::AnyHit);
      CHECK(ah.agreeing == ah.rays);
      total += bf.rays;
      ties += bf.ties;
    }
  }
  // Most rays go through an edge or a vertex: ties must have been exercised.
  CHECK(ties * 2 > total);
}

TEST_CASE("exact search: the tree filter finds what brute force finds", "[robustness][exact]") {
  // Random rays through random and needle-shaped triangles: the tree's boxes must never
  // drop a candidate, whatever the builder.
  for (const std::string scene_name :
       {"proc:random:n=3000", "proc:needles:n=1000", "proc:soup", "proc:sphere:n=4@translate=1e7"}) {
    const Scene s = load_scene(scene_name, true);
    RaySetOptions ro;
    ro.width = ro.height = 16;
    std::vector<Ray> rays = make_primary(s.bounds(), ro).rays;
    const RaySet rnd = make_random(s.bounds(), ro);
    rays.insert(rays.end(), rnd.rays.begin(), rnd.rays.end());
    for (const std::string p : {"median", "lbvh", "embree_high"}) {
      INFO(p << " on " << scene_name);
      const Tree t = build(p, s, 2);
      uint64_t hits = 0;
      for (const Ray& r : rays) {
        const ExactClosest a = exact_closest_hit(s, nullptr, r), b = exact_closest_hit(s, &t, r);
        REQUIRE(a.tied == b.tied);
        hits += a.hit();
      }
      if (scene_name != "proc:needles:n=1000") CHECK(hits > 0);  // needles 1e-6 thick: no ray hits them
    }
  }
}

TEST_CASE("exact agreement on the default meshes and the robustness corpus (reported)", "[robustness][exact]") {
  // Not held to 100%: a ray that passes within a rounding of an edge between two
  // triangles at different depths may be given the neighbour by the float test. The
  // numbers are printed; the check is that the exact search ran on every sampled ray
  // and that the watertight traversal is wrong only on a small fraction.
  std::vector<std::string> scenes = default_scenes();
  for (const CorpusScene& c : robustness_corpus()) scenes.push_back(c.scene);
#ifdef BVHLAB_SANITIZED
  const uint32_t sample = 32;
#else
  const uint32_t sample = 256;
#endif
  for (const std::string& name : scenes) {
    const Scene s = load_scene(name, true);
    const Tree t = build("binned_sah", s, 2);
    RaySetOptions ro;
    ro.width = ro.height = 64;
    for (const RaySet& rs : {make_primary(s.bounds(), ro), make_random(s.bounds(), ro)}) {
      if (s.included_count() == 0) continue;
      const auto t0 = std::chrono::steady_clock::now();
      const ExactAgreement a = verify_exact(s, t, rs.rays, rs.query, sample);
      const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
      std::printf("exact  %-36s %-8s %4llu rays  agree %.4f  ties %llu  starting on a surface %llu  %.0f ms\n",
                  name.c_str(), rs.name.c_str(), (unsigned long long)a.rays, a.fraction, (unsigned long long)a.ties,
                  (unsigned long long)a.starts_on_surface, ms);
      INFO(name << " " << rs.name << ": " << describe(a, rs.rays));
      CHECK(a.rays == std::min<uint64_t>(sample, rs.rays.size()));
      // Rays that start exactly on a triangle are decided by the sign of a rounded 0
      // (exact.hpp); they are counted apart. The random set no longer makes them (a
      // flat box gets depth), so this is 0 today.
      CHECK(double(a.rays - a.agreeing - a.starts_on_surface) <= 0.01 * double(a.rays));
    }
  }
}

TEST_CASE("eval writes rays.<set>.agree_with_exact", "[robustness][exact]") {
  const std::string d = scratch_dir("exact_eval");
  const std::string tree = d + "/t.bvh", json = d + "/e.json";
  REQUIRE(run_cmd({"build", "proc:soup", "--builder", "lbvh", "--tree", tree, "--quiet"}).code == 0);
  const auto r = run_cmd({"eval", "proc:soup", "--tree", tree, "--rays", "primary,shadow,random", "--no-embree",
                          "--width", "32", "--json", json, "--quiet"});
  INFO(r.err);
  REQUIRE(r.code == 0);
  const auto j = nlohmann::json::parse(slurp(json));
  for (const char* set : {"primary", "shadow", "random"}) {
    INFO(set);
    const auto& s = j["rays"][set];
    REQUIRE(s.contains("agree_with_exact"));
    const auto& e = s["exact"];
    CHECK(e["rays"].get<uint64_t>() == std::min<uint64_t>(kDefaultExactSample, s["count"].get<uint64_t>()));
    CHECK(s["agree_with_exact"].get<double>() == double(e["agreeing"].get<uint64_t>()) / e["rays"].get<double>());
    // Only rays that start on a triangle may disagree (none do now that random origins
    // leave the soup's plane).
    CHECK(e["agreeing"].get<uint64_t>() + e["starts_on_surface"].get<uint64_t>() == e["rays"].get<uint64_t>());
  }
  CHECK(j["rays"]["primary"]["agree_with_exact"].get<double>() == 1.0);

  // --exact-rays: another sample size, 0 for none, a negative one is a usage error.
  const std::string json16 = d + "/e16.json", json0 = d + "/e0.json";
  REQUIRE(run_cmd({"eval", "proc:soup", "--tree", tree, "--rays", "primary", "--no-embree", "--width", "32",
                   "--exact-rays", "16", "--json", json16, "--quiet"})
              .code == 0);
  CHECK(nlohmann::json::parse(slurp(json16))["rays"]["primary"]["exact"]["rays"].get<uint64_t>() == 16);
  REQUIRE(run_cmd({"eval", "proc:soup", "--tree", tree, "--rays", "primary", "--no-embree", "--width", "32",
                   "--exact-rays", "0", "--json", json0, "--quiet"})
              .code == 0);
  CHECK_FALSE(nlohmann::json::parse(slurp(json0))["rays"]["primary"].contains("agree_with_exact"));
  const auto bad = run_cmd({"eval", "proc:soup", "--tree", tree, "--exact-rays", "-3", "--quiet"});
  CHECK(bad.code == 2);
  CHECK(bad.err.find("--exact-rays") != std::string::npos);
}

TEST_CASE("stress isolation: a crash, a hang and a silent exit are outcomes", "[robustness][stress]") {
  const IsolatedOutcome ok = run_isolated(
      [](int fd) {
        const char line[] = "{\"phase\":\"work\"}\n{\"outcome\":\"ok\"}\n";
        (void)!::write(fd, line, sizeof line - 1);
      },
      30);
  CHECK(ok.outcome == "ok");
  const IsolatedOutcome segv = run_isolated(
      [](int fd) {
        const char line[] = "{\"phase\":\"build\"}\n";
        (void)!::write(fd, line, sizeof line - 1);
        ::raise(SIGSEGV);
      },
      30);
  CHECK(segv.outcome == "crash");
  CHECK(segv.message.find("signal 11") != std::string::npos);
  CHECK(segv.message.find("in build") != std::string::npos);
  const IsolatedOutcome silent = run_isolated([](int) { ::_exit(3); }, 30);
  CHECK(silent.outcome == "crash");
  CHECK(silent.message.find("status 3") != std::string::npos);
  const auto t0 = std::chrono::steady_clock::now();
  const IsolatedOutcome hang = run_isolated(
      [](int) {
        for (;;) ::pause();
      },
      0.5);
  CHECK(hang.outcome == "timeout");
  CHECK(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() < 10.0);
}

TEST_CASE("bvhlab stress off a terminal: one progress line per finished scene", "[robustness][stress]") {
  const auto r = run_cmd({"stress", "--scene", "proc:single", "--scene", "proc:random:n=2", "--builder", "median"});
  INFO(r.err);
  REQUIRE(r.code == 0);
  CHECK(r.err.find("stress: [1/2] proc:single: 1 cases, ") != std::string::npos);
  CHECK(r.err.find("stress: [2/2] proc:random:n=2: 1 cases, ") != std::string::npos);
  CHECK(r.err.find("\033[K") == std::string::npos);  // no terminal codes in a log
}

TEST_CASE("bvhlab stress on a corpus subset: no crash, timeout or invariant violation of ours", "[robustness][stress]") {
  const std::string d = scratch_dir("stress");
  std::vector<std::string> args{"stress", "--json", d + "/stress.json", "--markdown", d + "/stress.md",
                                "--timeout", "60", "--threads", "2", "--quiet"};
  for (const char* s : {"proc:empty", "proc:single", "proc:random:n=2", "proc:identical:n=1000",
                        "proc:coincident:n=1000", "proc:degenerate:n=1000", "proc:needles:n=1000", "proc:nan_mixed",
                        "proc:sphere:n=3@scale=1e18", "proc:sphere:n=3@scale=1e-30", "proc:flat", "proc:soup"}) {
    args.push_back("--scene");
    args.push_back(s);
  }
  std::vector<std::string> ours;
  for (const std::string& p : stress_pipelines())
    if (p.rfind("embree", 0) != 0) ours.push_back(p);
  for (const std::string& p : ours) {
    args.push_back("--builder");
    args.push_back(p);
  }
  const auto r = run_cmd(args);
  INFO(r.err);
  CHECK(r.code == 0);
  const auto j = nlohmann::json::parse(slurp(d + "/stress.json"));
  REQUIRE(j["cases"].size() == 12 * ours.size());
  for (const auto& c : j["cases"]) {
    INFO(c.dump());
    const std::string oc = c["outcome"].get<std::string>();
    CHECK((oc == "ok" || oc == "clear-error"));
    if (oc != "ok") continue;
    // The same rays through both wide layouts, with the kernel this CPU runs: the
    // binary kernel's closest hits, ray for ray.
    for (const char* layout : {"bvh4", "bvh8"}) {
      INFO(layout);
      REQUIRE(c["layouts"].contains(layout));
      const nlohmann::json& l = c["layouts"][layout];
      CHECK(l["outcome"] == "ok");
      CHECK(l["kernel"] == bvhlab::to_string(bvhlab::pick_kernel(layout[3] - '0', "")));
      CHECK(l["differ_from_bvh2"] == 0);
    }
  }
  CHECK(slurp(d + "/stress.md").find("| scene | what it tests |") == 0);
}

TEST_CASE("every builder and pass of ours: identical tree bytes for 1, 2, 8 threads and 3 runs at 10^6 triangles (10^5 under the sanitizers, slow builders and passes, and passes after binned_sah, at 1 and 8 only)",
          "[robustness][determinism]") {
  // tests/test_builders.cpp holds every builder to this on scenes up to 120k
  // triangles; at 10^6 the parallel paths split deeper (more subtree tasks, parallel
  // binning at every level) and passes run on big trees.
#ifdef BVHLAB_SANITIZED
  const Scene s = load_scene("proc:random:n=100000", true);
#else
  const Scene s = load_scene("proc:random:n=1000000", true);
#endif
  const uint64_t h = scene_hash(s);
  std::vector<std::string> pipelines = Registry::instance().builder_names();
  // Each pass after a Morton tree (lbvh) at every count, and after a top-down SAH tree
  // (binned_sah) at 1 and 8 threads only: reinsert after binned_sah alone took a minute
  // of five runs.
  // Under the sanitizers, each pass after lbvh only, every pipeline at 8 threads only
  // against 1 (test_trees.hpp's rule: a constant per builder and per pass); memory
  // errors in the parallel paths are what they look for, and 8 threads split the work
  // the most ways.
  for (const std::string& pass : Registry::instance().pass_names()) {
    pipelines.push_back("lbvh+" + pass);
    if (!test::kSanitized) pipelines.push_back("binned_sah+" + pass);
  }
  for (const std::string& p : pipelines) {
    const RegistryEntry& builder = *Registry::instance().find(split_stage(split_pipeline_stages(p)[0]).first);
    // Embree's builders are references, not held to bvhlab's rule: test_builders.cpp
    // reports their differences at 120k triangles. The slow ones of ours (seconds per
    // build here, a slow builder or pass: sbvh's spatial search on these overlapping
    // triangles, reinsert's branch and bound) run each thread
    // against 1 thread once, at 8 threads (more tasks than cores, so the most ways the
    // work is split); test_builders.cpp repeats them at 1, 2 and 8 at smaller sizes.
    if (builder.props.reference) continue;
    bool slow = builder.props.slow;
    for (const std::string& stage : split_pipeline_stages(p))
      slow |= Registry::instance().find(split_stage(stage).first)->props.slow;
    const bool once = slow || p.rfind("binned_sah+", 0) == 0 || test::kSanitized;
    const std::vector<unsigned> counts = once ? std::vector<unsigned>{8u} : std::vector<unsigned>{1u, 2u, 8u, 2u, 8u};
    const auto t0 = std::chrono::steady_clock::now();
    INFO(p);
    const std::string first = encode_tree(build(p, s, 1), s.triangle_count(), h);
    bool same = true;
    for (unsigned threads : counts) {
      const bool eq = encode_tree(build(p, s, threads), s.triangle_count(), h) == first;
      if (!eq) std::printf("determinism  %-24s differs at %u threads\n", p.c_str(), threads);
      same &= eq;
    }
    std::printf("determinism  %-24s %s  %.1f s\n", p.c_str(), same ? "identical" : "DIFFERS",
                std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    CHECK(same);
  }
}

TEST_CASE("every builder of ours gives the same tree bytes and hits whatever float mode the calling program set (the corpus, scaled scenes included)",
          "[robustness][float_mode]") {
  // bvhlab computes in IEEE arithmetic (core/float_mode.hpp); a host program that set
  // FTZ/DAZ for Embree must not get other trees or hits from it. Both runs of each
  // builder start from a calling thread in one mode or the other; everything the
  // pipeline does, including what runs on the calling thread, must come out the same.
  if (kFtzDazBits == 0) return;
  const uint32_t original = mxcsr();
  RaySetOptions ro;
  ro.width = ro.height = 32;
  ro.camera = CameraKind::Legacy;
  for (const CorpusScene& c : robustness_corpus()) {
    if (c.scene == "proc:identical:n=1000000") continue;  // 10^6 copies: the determinism test's size, not this one's
    // Under the sanitizers (memory errors are what they look for) the scaled scenes only,
    // where the two modes give different arithmetic.
    if (test::kSanitized && c.scene.find("@scale=") == std::string::npos) continue;
    const Scene s = load_scene(c.scene, true);
    std::vector<Ray> rays;
    if (!s.bounds().is_empty())
      for (const RaySet& rs : {make_primary(s.bounds(), ro), make_random(s.bounds(), ro)})
        rays.insert(rays.end(), rs.rays.begin(), rs.rays.end());
    for (const std::string& b : Registry::instance().builder_names()) {
      if (Registry::instance().find(b)->props.reference) continue;  // Embree's run flushed by design
      INFO(c.scene << " " << b);
      std::string bytes[2];
      std::vector<Hit> hits[2];
      for (int m = 0; m < 2; ++m) {
        set_mxcsr(with_mode(original, m == 0 ? FloatMode::ieee : FloatMode::flush_denormals));
        const Tree t = build(b, s, 2);
        bytes[m] = encode_tree(t, s.triangle_count(), scene_hash(s));
        hits[m].resize(rays.size());
        Executor exec(2);
        Traverser(t, s).trace_parallel(rays, Query::ClosestHit, hits[m], exec);
        set_mxcsr(original);
      }
      CHECK(bytes[0] == bytes[1]);
      CHECK((hits[0].empty() || std::memcmp(hits[0].data(), hits[1].data(), hits[0].size() * sizeof(Hit)) == 0));
    }
  }
}

}  // namespace test_robustness_cases
