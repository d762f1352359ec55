// Wide layouts (builders/collapse_wide.hpp, traversal/traverse_wide.hpp): the collapse
// keeps every reference and box, is deterministic, the SAH collapse is never worse than
// the greedy one by the wide SAH it minimizes, and every kernel on every layout gives
// the binary kernel's closest hits bit for bit, and brute force's.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include "builders/builder.hpp"
#include "builders/collapse_wide.hpp"
#include "builders/embree.hpp"
#include "core/error.hpp"
#include "datasets/scenes.hpp"
#include "metrics/sah.hpp"
#include "metrics/wide_stats.hpp"
#include "traversal/rays.hpp"
#include "traversal/reference.hpp"
#include "traversal/traverse.hpp"
#include "traversal/traverse_wide.hpp"
#include "cli_helpers.hpp"
#include "test_trees.hpp"

using namespace bvhlab;

namespace {

const std::vector<std::string> kLayouts = {"bvh4:collapse=greedy", "bvh4:collapse=sah", "bvh8:collapse=greedy",
                                           "bvh8:collapse=sah", "bvh8:collapse=sah,pack=1"};

template <int W>
std::string bytes_of(const WideTree<W>& t) {
  std::string b(t.nodes.size() * sizeof(WideNode<W>) + t.refs.size() * 4, '\0');
  std::memcpy(b.data(), t.nodes.data(), t.nodes.size() * sizeof(WideNode<W>));
  std::memcpy(b.data() + t.nodes.size() * sizeof(WideNode<W>), t.refs.data(), t.refs.size() * 4);
  return b;
}

// The structure: every child index above its parent's and reached once, leaf ranges
// tiling the triangle slots, the same multiset of references as the binary tree, and
// every box holding what is below it.
template <int W>
void check_wide(const WideTree<W>& w, const Tree& t, const Scene& s) {
  if (t.nodes.empty()) {
    CHECK(w.nodes.empty());
    return;
  }
  REQUIRE(!w.nodes.empty());
  std::vector<int> reached(w.nodes.size(), 0);
  std::vector<Aabb> node_box(w.nodes.size());
  node_box[0] = w.bounds;
  reached[0] = 1;
  std::vector<int> slot_used(w.refs.size(), 0);
  for (size_t i = 0; i < w.nodes.size(); ++i) {
    const WideNode<W>& n = w.nodes[i];
    int used = 0;
    for (int k = 0; k < W; ++k) {
      if (n.empty(k)) continue;
      ++used;
      const Aabb b = n.box(k);
      CHECK(node_box[i].contains(b));
      if (n.is_leaf(k)) {
        REQUIRE(uint64_t(n.child[k]) + n.count[k] <= w.refs.size());
        CHECK(n.child[k] % w.pack == 0);
        for (uint32_t r = n.child[k]; r < n.child[k] + n.count[k]; ++r) {
          ++slot_used[r];
          REQUIRE(w.refs[r] != kEmptySlot);
          if (!t.spatial_splits) CHECK(b.contains(s.triangles[w.refs[r]].bounds()));
        }
      } else {
        REQUIRE(n.child[k] > i);
        REQUIRE(n.child[k] < w.nodes.size());
        ++reached[n.child[k]];
        node_box[n.child[k]] = b;
      }
    }
    CHECK(used >= 1);
  }
  CHECK(std::all_of(reached.begin(), reached.end(), [](int r) { return r == 1; }));
  // Every slot in one leaf, or padding (kEmptySlot) that no leaf covers.
  for (size_t r = 0; r < w.refs.size(); ++r) CHECK(slot_used[r] == (w.refs[r] == kEmptySlot ? 0 : 1));
  CHECK(w.refs.size() % w.pack == 0);
  std::vector<uint32_t> a, b = t.refs;
  for (uint32_t r : w.refs)
    if (r != kEmptySlot) a.push_back(r);
  std::sort(a.begin(), a.end());
  std::sort(b.begin(), b.end());
  CHECK(a == b);
}

template <int W>
void check_same_hits(const WideTree<W>& w, const Tree& t, const Scene& s, const std::vector<RaySet>& sets,
                     Executor& exec) {
  const Traverser binary(t, s);
  for (Kernel k : available_kernels(W)) {
    INFO("kernel " << to_string(k));
    const WideTraverser<W> wide(w, s, k);
    for (const RaySet& set : sets) {
      INFO(set.name);
      std::vector<Hit> ref(set.rays.size()), got(set.rays.size()), timed(set.rays.size());
      std::vector<RayCounters> cr(set.rays.size()), cw(set.rays.size());
      binary.trace_counted(set.rays, set.query, ref, cr, exec);
      wide.trace_counted(set.rays, set.query, got, cw, exec);
      wide.trace(set.rays, set.query, timed);
      size_t differ = 0;
      for (size_t i = 0; i < ref.size(); ++i) {
        const bool same = set.query == Query::AnyHit
                              ? ref[i].hit() == got[i].hit()
                              : (ref[i].tri == got[i].tri && std::memcmp(&ref[i].t, &got[i].t, 4) == 0 &&
                                 std::memcmp(&ref[i].u, &got[i].u, 4) == 0 && std::memcmp(&ref[i].v, &got[i].v, 4) == 0);
        differ += !same;
        differ += std::memcmp(&got[i], &timed[i], sizeof(Hit)) != 0;  // timing kernel = counting kernel
      }
      CHECK(differ == 0);
    }
  }
}

}  // namespace

TEST_CASE("layouts parse with typed keys and name what is wrong", "[wide]") {
  const Layout l = Layout::parse("bvh8:collapse=greedy");
  CHECK(l.config.width == 8);
  CHECK(l.config.collapse == Collapse::Greedy);
  CHECK(l.text() == "bvh8:collapse=greedy,max_leaf_size=8,pack=4,ct=1,ci=1");
  CHECK(Layout::parse("bvh4").config.collapse == Collapse::Sah);
  CHECK(Layout::parse("bvh2").config.width == 2);
  CHECK_THROWS_WITH(Layout::parse("bvh16"), Catch::Contains("unknown layout 'bvh16'"));
  CHECK_THROWS_WITH(Layout::parse("bvh4:collapse=best"), Catch::Contains("collapse"));
  CHECK_THROWS_WITH(Layout::parse("bvh4:leaf=3"), Catch::Contains("unknown key 'leaf'"));
  CHECK_THROWS_AS(Layout::parse("bvh2:collapse=sah"), InputError);
  CHECK_THROWS_AS(pick_kernel(4, "avx2"), InputError);  // no 4-wide AVX2 kernel
  CHECK_THROWS_AS(pick_kernel(8, "neon"), InputError);
  CHECK(pick_kernel(8, "scalar") == Kernel::Scalar);
}

TEST_CASE("every registered builder and pass, every layout and kernel: the binary kernel's hits bit for bit, "
          "and brute force's",
          "[wide][builders]") {
  const std::vector<std::string> pipelines = test::every_pipeline();
  Executor exec(2);
  for (const char* name : {"cgal:bunny00", "cgal:fandisk", "proc:teapot_in_stadium:n=10", "proc:identical:n=50",
                           "proc:single"}) {
    const Scene s = load_scene(name, true);
    const BuildInput in = make_build_input(s);
    const auto sets = make_ray_sets(s, ray_set_names(), test::small_rays());
    for (const std::string& p : pipelines) {
      const Tree t = Pipeline::parse(p).run(s, in, exec);
      REQUIRE(check_tree(t, s).empty());
      for (const std::string& lt : kLayouts) {
        INFO(name << " / " << p << " / " << lt);
        const LayoutConfig cfg = Layout::parse(lt).config;
        if (cfg.width == 4) {
          const WideTree<4> w = collapse_wide<4>(t, cfg);
          check_wide(w, t, s);
          check_same_hits(w, t, s, sets, exec);
        } else {
          const WideTree<8> w = collapse_wide<8>(t, cfg);
          check_wide(w, t, s);
          check_same_hits(w, t, s, sets, exec);
        }
      }
    }
    // Brute force, once per scene, through the widest layout of one SAH tree.
    const Tree t = Pipeline::parse("binned_sah").run(s, in, exec);
    const WideTree<8> w = collapse_wide<8>(t, Layout::parse("bvh8").config);
    const WideTraverser<8> wide(w, s, pick_kernel(8, ""));
    for (const RaySet& set : sets) {
      std::vector<Hit> hits(set.rays.size());
      wide.trace(set.rays, set.query, hits);
      const Agreement a = compare_hits(hits, brute_force(s, set.rays, set.query, exec), set.query, "brute_force");
      INFO(name << " " << set.name);
      CHECK(a.fraction == 1.0);
    }
  }
}

TEST_CASE("wide layouts on the edge-hitting corpus: rays through shared edges and vertices never miss, at every scale",
          "[wide]") {
  const int n = 8;
  const std::vector<std::pair<float, Vec3>> frames{
      {1.f, {0, 0, 0}}, {0x1p-10f, {0, 0, 0}}, {0x1p10f, {0, 0, 0}}, {0.1f, {0, 0, 0}}, {1e4f, {1e5f, 1e5f, 1e5f}}};
  const std::vector<Vec3> dirs{{0, 0, -1}, {0.25f, 0.25f, -1}, {1, 1, -1}, {0.3f, -0.7f, -0.2f}};
  for (const auto& [scale, offset] : frames) {
    const Scene s = test::grid_scene(n, scale, offset);
    const Tree t = test::median_tree(s, 2);
    std::vector<Ray> rays;
    for (int j = 1; j < 4 * n; ++j)
      for (int i = 1; i < 4 * n; ++i)
        for (Vec3 d : dirs) {
          Ray r;
          r.dir = d * scale;
          r.org = Vec3{float(i) * 0.25f * scale, float(j) * 0.25f * scale, 0.f} + offset - r.dir * 3.f;
          rays.push_back(r);
        }
    for (const std::string& lt : kLayouts) {
      const LayoutConfig cfg = Layout::parse(lt).config;
      auto misses = [&](const auto& w) {
        uint64_t m = 0;
        for (Kernel k : available_kernels(int(cfg.width))) {
          const std::decay_t<decltype(w)>& ww = w;
          using WT = std::decay_t<decltype(ww)>;
          const WideTraverser<WT::kWidth> trav(ww, s, k);
          for (const Ray& r : rays) m += !trav.closest_hit(r).hit() + !trav.any_hit(r).hit();
        }
        return m;
      };
      INFO("scale " << scale << " " << lt);
      if (cfg.width == 4) CHECK(misses(collapse_wide<4>(t, cfg)) == 0);
      else CHECK(misses(collapse_wide<8>(t, cfg)) == 0);
    }
  }
}

TEST_CASE("collapse: deterministic bytes, SAH collapse never above greedy's wide SAH, width 2 stats are the binary SAH",
          "[wide]") {
  Executor exec(2);
  const Scene s = load_scene("cgal:armadillo", true);
  const BuildInput in = make_build_input(s);
  for (const char* p : {"binned_sah", "lbvh", "embree_medium", "median"}) {
    INFO(p);
    const Tree t = Pipeline::parse(p).run(s, in, exec);
    // pack=1: the SAH collapse minimizes the wide SAH of metrics/wide_stats.hpp itself.
    const WideTree<8> g = collapse_wide<8>(t, Layout::parse("bvh8:collapse=greedy,pack=1").config);
    const WideTree<8> a = collapse_wide<8>(t, Layout::parse("bvh8:collapse=sah,pack=1").config);
    const WideTree<8> a2 = collapse_wide<8>(t, Layout::parse("bvh8:collapse=sah,pack=1").config);
    CHECK(bytes_of(a) == bytes_of(a2));
    Executor one(1), two(2);
    CHECK(bytes_of(collapse_wide<8>(t, Layout::parse("bvh8:pack=1").config, two)) == bytes_of(a));
    CHECK(bytes_of(collapse_wide<8>(t, Layout::parse("bvh8").config, two)) ==
          bytes_of(collapse_wide<8>(t, Layout::parse("bvh8").config, one)));
    CHECK(bytes_of(collapse_wide<4>(t, Layout::parse("bvh4:collapse=greedy").config, one)) ==
          bytes_of(collapse_wide<4>(t, Layout::parse("bvh4:collapse=greedy").config, two)));
    const LayoutStats sg = wide_stats(g), sa = wide_stats(a);
    CHECK(sa.sah.cost <= sg.sah.cost * (1 + 1e-12));
    CHECK(sa.nodes < t.nodes.size() / 4);
    CHECK(sg.fill_rate > 0.3);
    CHECK(sa.memory_bytes == wide_memory_bytes(a));
    // Merging leaves only when it lowers the cost: with ct = 0 nothing is worth a node
    // above the leaves, and the SAH collapse then merges as far as max_leaf_size allows.
    LayoutConfig merge = Layout::parse("bvh4:ct=0,max_leaf_size=16").config;
    const WideTree<4> m = collapse_wide<4>(t, merge);
    check_wide(m, t, s);
    const LayoutStats bin = binary_layout_stats(t);
    CHECK(bin.sah.cost == sah_cost(t).cost);
    CHECK(bin.fill_rate == 1.0);
  }
  // An empty tree and a one-leaf tree.
  const Tree empty;
  CHECK(collapse_wide<4>(empty, Layout::parse("bvh4").config).nodes.empty());
  const Scene one = load_scene("proc:single", true);
  const Tree leaf = Pipeline::parse("median").run(one, make_build_input(one), exec);
  const WideTree<8> w = collapse_wide<8>(leaf, Layout::parse("bvh8").config);
  REQUIRE(w.nodes.size() == 1);
  CHECK(w.nodes[0].count[0] == 1);
  CHECK(w.nodes[0].empty(1));
}

TEST_CASE("eval --layout/--kernel: the kernel named in the result ran, forced kernels give the same hits, bad "
          "layouts and kernels are one-line usage errors",
          "[wide][cli]") {
  using test::run_cmd;
  const std::string dir = test::scratch_dir("wide_cli");
  const std::string tree = dir + "/t.bvh";
  REQUIRE(run_cmd({"build", "cgal:bunny00", "--builder", "binned_sah", "--tree", tree, "--quiet"}).code == 0);
  auto eval = [&](const std::string& layout, const std::string& kernel, const std::string& json) {
    std::vector<std::string> a{"eval", "cgal:bunny00", "--tree", tree, "--layout", layout, "--rays", "primary,shadow",
                               "--width", "48", "--no-embree", "--exact-rays", "0", "--json", json, "--quiet"};
    if (!kernel.empty()) a.insert(a.end(), {"--kernel", kernel});
    return run_cmd(a);
  };
  // What a CPU without AVX2 runs (sse4), and without SSE4.1 (scalar), against the default.
  std::vector<std::string> kernels;
  for (Kernel k : available_kernels(8)) kernels.push_back(to_string(k));
  std::vector<nlohmann::json> results;
  for (const std::string& k : kernels) {
    INFO(k);
    const std::string json = dir + "/" + k + ".json";
    const test::CmdResult r = eval("bvh8", k, json);
    REQUIRE(r.code == 0);
    results.push_back(nlohmann::json::parse(test::slurp(json)));
    CHECK(results.back()["rays"]["primary"]["kernel"] == k);
    CHECK(results.back()["layout"]["width"] == 8);
  }
  for (const nlohmann::json& j : results)
    for (const char* set : {"primary", "shadow"}) {
      CHECK(j["rays"][set]["hits"] == results[0]["rays"][set]["hits"]);
      CHECK(j["rays"][set]["tri_tests"]["mean"] == results[0]["rays"][set]["tri_tests"]["mean"]);
      CHECK(j["rays"][set]["node_visits"]["mean"] == results[0]["rays"][set]["node_visits"]["mean"]);
    }
  const test::CmdResult bad_layout = eval("bvh16", "", dir + "/x.json");
  CHECK(bad_layout.code == 2);
  CHECK(bad_layout.err.find("bvh16") != std::string::npos);
  const test::CmdResult bad_kernel = eval("bvh4", "avx2", dir + "/x.json");
  CHECK(bad_kernel.code == 2);
  CHECK(bad_kernel.err.find("avx2") != std::string::npos);
  CHECK_FALSE(std::filesystem::exists(dir + "/x.json"));
}

TEST_CASE("embree4 and embree8: Embree's own wide trees hold every triangle, stay in their boxes and give the binary "
          "kernel's hits bit for bit with every kernel",
          "[wide][embree]") {
  Executor exec(2);
  for (const char* name : {"cgal:bunny00", "proc:teapot_in_stadium:n=10", "proc:identical:n=50", "proc:single"}) {
    const Scene s = load_scene(name, true);
    const BuildInput in = make_build_input(s);
    const auto sets = make_ray_sets(s, ray_set_names(), test::small_rays());
    const Tree t = Pipeline::parse("binned_sah").run(s, in, exec);
    for (const char* lt : {"embree4", "embree8", "embree8:quality=low", "embree8:quality=high", "embree4:max_leaf_size=2"}) {
      INFO(name << " / " << lt);
      const Layout l = Layout::parse(lt);
      REQUIRE(l.config.collapse == Collapse::Embree);
      EmbreeConfig cfg;
      cfg.quality = l.config.quality;
      cfg.common.max_leaf_size = l.config.max_leaf_size;
      auto check = [&](const auto& w) {
        using WT = std::decay_t<decltype(w)>;
        // Every included triangle at least once (HIGH may split one over leaves), nothing else.
        std::vector<int> seen(s.triangle_count(), 0);
        for (uint32_t r : w.refs)
          if (r != kEmptySlot) ++seen[r];
        for (uint32_t i = 0; i < s.triangle_count(); ++i) CHECK((seen[i] > 0) == !s.is_excluded(i));
        if (cfg.quality != EmbreeQuality::High) {
          // Each once, so the structure checks of a collapse apply (against the binary
          // tree's references, which are every included triangle once too).
          Tree ids;
          ids.refs = t.refs;
          ids.nodes = t.nodes;
          check_wide(w, ids, s);
        }
        for (const WideNode<WT::kWidth>& n : w.nodes)
          for (int k = 0; k < WT::kWidth; ++k)
            if (n.is_leaf(k)) CHECK(n.count[k] <= cfg.common.max_leaf_size * (cfg.quality == EmbreeQuality::High ? 2u : 1u));
        check_same_hits(w, t, s, sets, exec);
      };
      if (l.config.width == 4) check(build_embree_wide<4>(in, cfg, exec));
      else check(build_embree_wide<8>(in, cfg, exec));
    }
  }
  CHECK_THROWS_AS(Layout::parse("embree8:max_leaf_size=33"), InputError);
  CHECK_THROWS_AS(Layout::parse("embree4:collapse=sah"), InputError);
}
