// Wide layouts (layouts/layout.hpp, traversal/traverse_wide.hpp): every layout of the
// registry keeps every reference and box, is deterministic (unless it is another
// library's), and with every kernel gives the binary kernel's closest hits bit for bit,
// and brute force's; the SAH collapse is never worse than the greedy one by the wide
// SAH it minimizes (layouts/collapse.hpp).
#include <catch2/catch.hpp>

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <set>
#include <string>
#include <variant>
#include <vector>

#include "builders/builder.hpp"
#include "core/error.hpp"
#include "datasets/scenes.hpp"
#include "layouts/collapse.hpp"
#include "layouts/layout.hpp"
#include "metrics/sah.hpp"
#include "metrics/wide_stats.hpp"
#include "traversal/rays.hpp"
#include "traversal/reference.hpp"
#include "traversal/traverse.hpp"
#include "traversal/traverse_wide.hpp"
#include "cli_helpers.hpp"
#include "test_trees.hpp"

// Each test file's names live in a namespace of their own, so that the files can be
// compiled together (tests/CMakeLists.txt: a unity build).
namespace test_wide_cases {

using namespace bvhlab;

namespace {

template <int W>
std::string bytes_of(const WideTree<W>& t) {
  const size_t nb = t.nodes.size() * sizeof(WideNode<W>), qb = t.qnodes.size() * sizeof(QuantNode<W>);
  std::string b(nb + qb + t.refs.size() * 4, '\0');
  std::memcpy(b.data(), t.nodes.data(), nb);
  if (qb) std::memcpy(b.data() + nb, t.qnodes.data(), qb);
  std::memcpy(b.data() + nb + qb, t.refs.data(), t.refs.size() * 4);
  return b;
}

// A quantized tree's grid nodes against its exact ones: the same slots, children and
// leaves (a leaf at most 7 packs, within the node's first 32), and every grid box
// holding its exact box.
template <int W>
void check_quantized(const WideTree<W>& w) {
  REQUIRE(w.qnodes.size() == w.nodes.size());
  CHECK(w.pack == 4);
  size_t bad = 0;
  for (size_t i = 0; i < w.nodes.size(); ++i) {
    const WideNode<W>& n = w.nodes[i];
    const QuantNode<W>& q = w.qnodes[i];
    for (int s = 0; s < W; ++s) {
      bad += n.empty(s) != q.empty(s);
      if (n.empty(s)) continue;
      bad += n.is_leaf(s) != q.is_leaf(s);
      if (n.is_leaf(s)) {
        bad += q.leaf_first(s) != n.child[s];
        bad += q.leaf_packs(s) != (n.count[s] + 3) / 4;
      } else {
        bad += q.child(s) != n.child[s];
      }
      bad += !q.box(s).contains(n.box(s));
    }
  }
  CHECK(bad == 0);
}

// The structure: every child index above its parent's and reached once, leaf ranges
// tiling the triangle slots, the references of what it was made from (the binary
// tree's, as a multiset; for a layout made from the scene alone, every included
// triangle once, or at least once where it splits triangles), and every box holding
// what is below it (where no triangle is split over leaves).
template <int W>
void check_wide(const WideTree<W>& w, const Tree& t, const Scene& s, bool from_scene = false) {
  if (from_scene ? s.included_count() == 0 : t.nodes.empty()) {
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
          if (!w.spatial_splits) CHECK(b.contains(s.triangles[w.refs[r]].bounds()));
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
  if (w.quantized()) check_quantized(w);
  // Every slot in one leaf, or padding (kEmptySlot) that no leaf covers.
  for (size_t r = 0; r < w.refs.size(); ++r) CHECK(slot_used[r] == (w.refs[r] == kEmptySlot ? 0 : 1));
  CHECK(w.refs.size() % w.pack == 0);
  std::vector<uint32_t> a, b = from_scene ? test::included_ids(s) : t.refs;
  for (uint32_t r : w.refs)
    if (r != kEmptySlot) a.push_back(r);
  std::sort(a.begin(), a.end());
  std::sort(b.begin(), b.end());
  if (from_scene && w.spatial_splits) a.erase(std::unique(a.begin(), a.end()), a.end());
  CHECK(a == b);
}

// The binary kernel's hits of each set, which every wide tree of `t` must give.
std::vector<std::vector<Hit>> binary_hits(const Tree& t, const Scene& s, const std::vector<RaySet>& sets, Executor& exec) {
  const Traverser binary(t, s);
  std::vector<std::vector<Hit>> out;
  for (const RaySet& set : sets) {
    std::vector<Hit> ref(set.rays.size());
    std::vector<RayCounters> cr(set.rays.size());
    binary.trace_counted(set.rays, set.query, ref, cr, exec);
    out.push_back(std::move(ref));
  }
  return out;
}

// Every kernel this CPU runs for width W: `want`'s hits bit for bit (closest hit: the
// triangle, t, u and v; any hit: hit or miss), from the counting and the timing kernel,
// and the scalar kernel's counters (box, triangle, node and leaf counts) ray for ray.
template <int W>
void check_same_hits(const WideTree<W>& w, const Scene& s, const std::vector<RaySet>& sets,
                     const std::vector<std::vector<Hit>>& want, Executor& exec) {
  std::vector<std::vector<RayCounters>> scalar_counts;
  for (Kernel k : available_kernels(W)) {
    INFO("kernel " << to_string(k));
    const WideTraverser<W> wide(w, s, k);
    for (size_t n = 0; n < sets.size(); ++n) {
      const RaySet& set = sets[n];
      const std::vector<Hit>& ref = want[n];
      INFO(set.name);
      std::vector<Hit> got(set.rays.size()), timed(set.rays.size());
      std::vector<RayCounters> cw(set.rays.size());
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
      if (scalar_counts.size() < sets.size()) {
        scalar_counts.push_back(std::move(cw));
      } else {
        const std::vector<RayCounters>& sc = scalar_counts[n];
        CHECK(std::memcmp(sc.data(), cw.data(), sc.size() * sizeof(RayCounters)) == 0);
      }
    }
  }
}

// A layout's wide tree made on one thread, and checked to be the same bytes made on 2
// and 8 threads, unless the layout is another library's (LayoutProperties::reference).
AnyWideTree make_deterministic(const Layout& l, const Tree& t, const Scene& s) {
  Executor one(1);
  AnyWideTree w = l.make(t, s, one);
  if (l.entry->props.reference) return w;
  for (unsigned threads : {2u, 8u}) {
    INFO(threads << " threads");
    Executor exec(threads);
    const AnyWideTree again = l.make(t, s, exec);
    std::visit([&](const auto& a) { CHECK(bytes_of(std::get<std::decay_t<decltype(a)>>(again)) == bytes_of(a)); }, w);
  }
  return w;
}

}  // namespace

TEST_CASE("layouts parse with typed keys and name what is wrong", "[wide]") {
  const Layout l = Layout::parse("bvh8:collapse=greedy");
  CHECK(l.config.width == 8);
  CHECK(l.config.collapse == "greedy");
  CHECK(l.text() == "bvh8:collapse=greedy,max_leaf_size=8,pack=4,ct=1,ci=1");
  CHECK(Layout::parse("bvh4").config.collapse == "sah");
  CHECK(Layout::parse("bvh2").config.width == 2);
  CHECK(Layout::parse("bvh2").binary());
  CHECK(Layout::parse("embree8").config.collapse == "embree");
  CHECK_THROWS_WITH(Layout::parse("bvh16"), Catch::Contains("unknown layout 'bvh16'"));
  CHECK_THROWS_WITH(Layout::parse("bvh4:collapse=best"), Catch::Contains("collapse"));
  CHECK_THROWS_WITH(Layout::parse("bvh4:leaf=3"), Catch::Contains("unknown key 'leaf'"));
  CHECK_THROWS_AS(Layout::parse("bvh2:collapse=sah"), InputError);
  CHECK_THROWS_AS(pick_kernel(4, "avx2"), InputError);  // no 4-wide AVX2 kernel
  CHECK_THROWS_AS(pick_kernel(8, "neon"), InputError);
  CHECK(pick_kernel(8, "scalar") == Kernel::Scalar);
}

TEST_CASE("the layout registry: every entry parses by its name to its width, its canonical text reads back the same, "
          "bvh2 makes no wide tree",
          "[wide]") {
  const Scene s = load_scene("proc:single", true);
  const Tree t = test::median_tree(s, 1);
  Executor exec(1);
  for (const LayoutEntry& e : LayoutRegistry::instance().entries()) {
    INFO(e.name);
    const Layout l = Layout::parse(e.name);
    CHECK(l.entry == &e);
    CHECK(l.config.width == e.width);
    CHECK(l.resolved["width"] == e.width);
    CHECK(Layout::parse(l.text()).text() == l.text());
    CHECK(l.binary() == (e.width == 2));
    CHECK_FALSE(e.summary.empty());
    if (l.binary()) CHECK_THROWS_WITH(l.make(t, s, exec), Catch::Contains("the binary tree itself"));
    else CHECK(width_of(l.make(t, s, exec)) == int(e.width));
  }
}

TEST_CASE("every registered builder and pass through every registered layout, every kernel: the binary kernel's "
          "hits bit for bit, the structure, the same bytes at 1, 2 and 8 threads, and brute force's hits",
          "[wide][builders]") {
  // Which layouts go through which pipeline's tree: tests/test_trees.hpp (all of them
  // in the release build, a fixed sample under the sanitizers).
  const std::vector<test::WideCheck> checks = test::wide_checks();
  const std::vector<std::string> variants = test::every_layout_variant();
  std::set<std::string> checked;
  Executor exec(2);
  for (const char* name : {"cgal:bunny00", "cgal:fandisk", "proc:teapot_in_stadium:n=10", "proc:identical:n=50",
                           "proc:single"}) {
    const Scene s = load_scene(name, true);
    const BuildInput in = make_build_input(s);
    const auto sets = make_ray_sets(s, ray_set_names(), test::small_rays());
    for (const test::WideCheck& c : checks) {
      const Tree t = Pipeline::parse(c.pipeline).run(s, in, exec);
      REQUIRE(check_tree(t, s).empty());
      const std::vector<std::vector<Hit>> want = binary_hits(t, s, sets, exec);
      for (const std::string& lt : c.layouts) {
        INFO(name << " / " << c.pipeline << " / " << lt);
        checked.insert(lt);
        const Layout l = Layout::parse(lt);
        std::visit(
            [&](const auto& w) {
              check_wide(w, t, s, l.entry->props.from_scene);
              check_same_hits(w, s, sets, want, exec);
            },
            make_deterministic(l, t, s));
      }
    }
    // Brute force, once per scene, through the widest layout of one SAH tree.
    const Tree t = Pipeline::parse("binned_sah").run(s, in, exec);
    const WideTree<8> w = collapse_wide<8>(t, CollapseConfig{});
    const WideTraverser<8> wide(w, s, pick_kernel(8, ""));
    for (const RaySet& set : sets) {
      std::vector<Hit> hits(set.rays.size());
      wide.trace(set.rays, set.query, hits);
      const Agreement a = compare_hits(hits, brute_force(s, set.rays, set.query, exec), set.query, "brute_force");
      INFO(name << " " << set.name);
      CHECK(a.fraction == 1.0);
    }
  }
  CHECK(checked == std::set<std::string>(variants.begin(), variants.end()));  // none left out by the sampling
}

TEST_CASE("wide layouts on the edge-hitting corpus: rays through shared edges and vertices never miss, at every scale",
          "[wide]") {
  const int n = 8;
  const std::vector<std::pair<float, Vec3>> frames{
      {1.f, {0, 0, 0}}, {0x1p-10f, {0, 0, 0}}, {0x1p10f, {0, 0, 0}}, {0.1f, {0, 0, 0}}, {1e4f, {1e5f, 1e5f, 1e5f}}};
  const std::vector<Vec3> dirs{{0, 0, -1}, {0.25f, 0.25f, -1}, {1, 1, -1}, {0.3f, -0.7f, -0.2f}};
  Executor exec(1);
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
    for (const std::string& lt : test::every_layout_variant()) {
      const Layout l = Layout::parse(lt);
      auto misses = [&](const auto& w) {
        using WT = std::decay_t<decltype(w)>;
        uint64_t m = 0;
        for (Kernel k : available_kernels(WT::kWidth)) {
          const WideTraverser<WT::kWidth> trav(w, s, k);
          for (const Ray& r : rays) m += !trav.closest_hit(r).hit() + !trav.any_hit(r).hit();
        }
        return m;
      };
      INFO("scale " << scale << " " << lt);
      CHECK(std::visit(misses, l.make(t, s, exec)) == 0);
    }
  }
}

TEST_CASE("collapse: deterministic bytes, SAH collapse never above greedy's wide SAH, width 2 stats are the binary SAH",
          "[wide]") {
  Executor exec(2);
  const Scene s = load_scene("cgal:armadillo", true);
  const BuildInput in = make_build_input(s);
  CollapseConfig greedy, greedy1, sah1;  // collapse=sah, pack=4 by default
  greedy.collapse = greedy1.collapse = Collapse::Greedy;
  greedy1.pack = sah1.pack = 1;
  for (const char* p : {"binned_sah", "lbvh", "embree_medium", "median"}) {
    INFO(p);
    const Tree t = Pipeline::parse(p).run(s, in, exec);
    // pack=1: the SAH collapse minimizes the wide SAH of metrics/wide_stats.hpp itself.
    const WideTree<8> g = collapse_wide<8>(t, greedy1);
    const WideTree<8> a = collapse_wide<8>(t, sah1);
    const WideTree<8> a2 = collapse_wide<8>(t, sah1);
    CHECK(bytes_of(a) == bytes_of(a2));
    Executor one(1), two(2);
    CHECK(bytes_of(collapse_wide<8>(t, sah1, two)) == bytes_of(a));
    CHECK(bytes_of(collapse_wide<8>(t, CollapseConfig{}, two)) == bytes_of(collapse_wide<8>(t, CollapseConfig{}, one)));
    CHECK(bytes_of(collapse_wide<4>(t, greedy, one)) == bytes_of(collapse_wide<4>(t, greedy, two)));
    const LayoutStats sg = wide_stats(g), sa = wide_stats(a);
    CHECK(sa.sah.cost <= sg.sah.cost * (1 + 1e-12));
    CHECK(sa.nodes < t.nodes.size() / 4);
    CHECK(sg.fill_rate > 0.3);
    CHECK(sa.memory_bytes == wide_memory_bytes(a));
    // Merging leaves only when it lowers the cost: with ct = 0 nothing is worth a node
    // above the leaves, and the SAH collapse then merges as far as max_leaf_size allows.
    CollapseConfig merge;
    merge.ct = 0.f;
    merge.max_leaf_size = 16;
    const WideTree<4> m = collapse_wide<4>(t, merge);
    check_wide(m, t, s);
    const LayoutStats bin = binary_layout_stats(t);
    CHECK(bin.sah.cost == sah_cost(t).cost);
    CHECK(bin.fill_rate == 1.0);
  }
  // An empty tree and a one-leaf tree.
  const Tree empty;
  CHECK(collapse_wide<4>(empty, CollapseConfig{}).nodes.empty());
  const Scene one = load_scene("proc:single", true);
  const Tree leaf = Pipeline::parse("median").run(one, make_build_input(one), exec);
  const WideTree<8> w = collapse_wide<8>(leaf, CollapseConfig{});
  REQUIRE(w.nodes.size() == 1);
  CHECK(w.nodes[0].count[0] == 1);
  CHECK(w.nodes[0].empty(1));
}

TEST_CASE("quantized layouts: 64- and 80-byte nodes, no area added where the boxes lie on the grid, leaves past 28 "
          "triangles split into nodes, grid-only entries counted, the binary kernel's hits",
          "[wide]") {
  Executor exec(1);
  static_assert(sizeof(QuantNode<8>) * 16 == sizeof(WideNode<8>) * 5);  // 80 against 256 bytes
  static_assert(sizeof(QuantNode<4>) * 2 == sizeof(WideNode<4>));
  auto counted = [&](const auto& w, const Scene& s, const RaySet& set) {
    constexpr int W = std::decay_t<decltype(w)>::kWidth;
    const WideTraverser<W> trav(w, s, Kernel::Scalar);
    std::vector<Hit> hits(set.rays.size());
    std::vector<RayCounters> c(set.rays.size());
    trav.trace_counted(set.rays, set.query, hits, c, exec);
    uint64_t grid_only = 0;
    for (const RayCounters& r : c) grid_only += r.grid_only_entries;
    return grid_only;
  };
  {
    // Integer coordinates in [0, 16]: every box lies on its node's grid (a cell of at
    // most 1, a power of two, from an integer origin), so the grid adds nothing.
    const Scene s = test::grid_scene(16, 1.f, {0, 0, 0});
    const Tree t = test::median_tree(s, 2);
    const auto sets = make_ray_sets(s, {"primary", "random"}, test::small_rays());
    for (const char* lt : {"bvh4q", "bvh8q"}) {
      INFO(lt);
      std::visit(
          [&](const auto& w) {
            const LayoutStats st = wide_stats(w);
            CHECK(st.quantized);
            CHECK(st.grid_area_ratio == 1.0);
            CHECK(st.sah.cost == st.sah_exact.cost);
            for (const RaySet& set : sets) CHECK(counted(w, s, set) == 0);
          },
          Layout::parse(lt).make(t, s, exec));
    }
  }
  {
    // A real mesh: the grid adds area and lets some boxes through, never fewer than the
    // exact ones; the nodes are a third of bvh8's and a half of bvh4's bytes.
    const Scene s = load_scene("cgal:bunny00", true);
    const Tree t = Pipeline::parse("binned_sah").run(s, make_build_input(s), exec);
    const auto sets = make_ray_sets(s, {"primary", "diffuse"}, test::small_rays());
    const WideTree<8> e8 = collapse_wide<8>(t, CollapseConfig{});
    const auto q8 = std::get<WideTree<8>>(Layout::parse("bvh8q").make(t, s, exec));
    const auto q4 = std::get<WideTree<4>>(Layout::parse("bvh4q").make(t, s, exec));
    const LayoutStats se = wide_stats(e8), sq = wide_stats(q8);
    REQUIRE(q8.nodes.size() == e8.nodes.size());  // no leaf here needed splitting
    CHECK(sq.inner_bytes * 256 == se.inner_bytes * 80);
    CHECK(sq.leaf_bytes == se.leaf_bytes);
    CHECK(wide_stats(q4).inner_bytes == q4.nodes.size() * 64);
    CHECK(sq.grid_area_ratio > 1.0);
    CHECK(sq.grid_mean_area_increase > 0.0);
    CHECK(sq.sah.cost > sq.sah_exact.cost);
    CHECK(sq.sah_exact.cost == Approx(se.sah.cost).epsilon(1e-12));
    uint64_t grid_only = 0;
    for (const RaySet& set : sets) grid_only += counted(q8, s, set);
    CHECK(grid_only > 0);
    // leaf=index: indices, 4 bytes a slot, and the scene's triangles they read, once each.
    const auto qi = std::get<WideTree<8>>(Layout::parse("bvh8q:leaf=index").make(t, s, exec));
    CHECK(qi.index_triangles == s.included_count());
    CHECK(wide_stats(qi).leaf_bytes == qi.refs.size() * 4 + s.included_count() * sizeof(Triangle));
  }
  {
    // One leaf of 150 copies of a triangle (no builder can split them): the encoder
    // makes it a node over pieces of at most 28, each within the leaf's box.
    std::vector<Triangle> tris(150, Triangle{{0, 0, 0}, {1, 0, 0}, {0, 1, 0}});
    const Scene s = test::scene_of(tris);
    const Tree t = test::median_tree(s, 150);
    REQUIRE(t.nodes.size() == 1);
    const auto sets = make_ray_sets(s, {"primary", "random"}, test::small_rays());
    const auto want = binary_hits(t, s, sets, exec);
    for (const char* lt : {"bvh4q", "bvh8q", "bvh8q:leaf=index"}) {
      INFO(lt);
      std::visit(
          [&](const auto& w) {
            constexpr int W = std::decay_t<decltype(w)>::kWidth;
            CHECK(w.nodes.size() > 1);
            for (const WideNode<W>& n : w.nodes)
              for (int k = 0; k < W; ++k) CHECK((!n.is_leaf(k) || n.count[k] <= 28));
            check_wide(w, t, s);
            check_same_hits(w, s, sets, want, exec);
          },
          Layout::parse(lt).make(t, s, exec));
    }
  }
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
      CHECK(j["rays"][set]["leaf_visits"] == results[0]["rays"][set]["leaf_visits"]);
    }
  const test::CmdResult bad_layout = eval("bvh16", "", dir + "/x.json");
  CHECK(bad_layout.code == 2);
  CHECK(bad_layout.err.find("bvh16") != std::string::npos);
  const test::CmdResult bad_kernel = eval("bvh4", "avx2", dir + "/x.json");
  CHECK(bad_kernel.code == 2);
  CHECK(bad_kernel.err.find("avx2") != std::string::npos);
  // On the binary layout: a kernel that exists elsewhere, and one that exists nowhere.
  const test::CmdResult simd_on_bvh2 = eval("bvh2", "avx2", dir + "/x.json");
  CHECK(simd_on_bvh2.code == 2);
  CHECK(simd_on_bvh2.err.find("layout bvh2 has the scalar kernel only") != std::string::npos);
  const test::CmdResult no_such = eval("bvh2", "avx1024", dir + "/x.json");
  CHECK(no_such.code == 2);
  CHECK(no_such.err.find("kernel 'avx1024': unknown; kernels: scalar, sse4, avx2, avx512") != std::string::npos);
  CHECK_FALSE(std::filesystem::exists(dir + "/x.json"));
}

TEST_CASE("embree4 and embree8: Embree's leaves hold at most max_leaf_size triangles (twice that under HIGH, whose "
          "leaves may hold pieces of one triangle), and its limit of 32 is the key's",
          "[wide][embree]") {
  // Their hits, structure and references: the registry-wide test above.
  Executor exec(2);
  for (const char* name : {"cgal:bunny00", "proc:teapot_in_stadium:n=10", "proc:identical:n=50", "proc:single"}) {
    const Scene s = load_scene(name, true);
    for (const char* lt : {"embree4", "embree8", "embree8:quality=low", "embree8:quality=high", "embree4:max_leaf_size=2"}) {
      INFO(name << " / " << lt);
      const Layout l = Layout::parse(lt);
      REQUIRE(l.config.collapse == "embree");
      const bool high = l.resolved["quality"] == "high";
      const uint32_t max_leaf = l.resolved["max_leaf_size"].get<uint32_t>() * (high ? 2u : 1u);
      std::visit(
          [&](const auto& w) {
            using WT = std::decay_t<decltype(w)>;
            CHECK(w.spatial_splits == high);
            for (const WideNode<WT::kWidth>& n : w.nodes)
              for (int k = 0; k < WT::kWidth; ++k)
                if (n.is_leaf(k)) CHECK(n.count[k] <= max_leaf);
          },
          l.make(Tree{}, s, exec));
    }
  }
  CHECK_THROWS_AS(Layout::parse("embree8:max_leaf_size=33"), InputError);
  CHECK_THROWS_AS(Layout::parse("embree4:collapse=sah"), InputError);
}

}  // namespace test_wide_cases
