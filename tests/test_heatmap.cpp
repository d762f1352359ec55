// The heatmap files' own parts (measure/heatmap.hpp); tests/check_heatmaps.py reads
// whole heatmaps back with numpy.
#include <catch2/catch.hpp>

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "core/error.hpp"
#include "core/tree_io.hpp"
#include "measure/heatmap.hpp"
#include "measure/report.hpp"
#include "tests/cli_helpers.hpp"

// Each test file's names live in a namespace of their own, so that the files can be
// compiled together (tests/CMakeLists.txt: a unity build).
namespace test_heatmap_cases {

using namespace bvhlab;

TEST_CASE("heatmap npy: NPY 1.0 header 64-aligned and little-endian uint32 data", "[heatmap]") {
  for (uint32_t rows : {1u, 3u, 64u, 1000u}) {
    const uint32_t cols = rows == 1000 ? 7 : rows;
    std::vector<uint32_t> v(size_t(rows) * cols);
    for (size_t i = 0; i < v.size(); ++i) v[i] = uint32_t(i * 2654435761u);
    const std::string b = encode_npy_u32(v, rows, cols);
    REQUIRE(b.substr(0, 8) == std::string("\x93NUMPY\x01\x00", 8));
    const size_t header = uint8_t(b[8]) | size_t(uint8_t(b[9])) << 8;
    const size_t data = 10 + header;
    CHECK(data % 64 == 0);
    CHECK(b[data - 1] == '\n');
    const std::string dict = b.substr(10, header);
    CHECK(dict.find("'descr': '<u4'") != std::string::npos);
    CHECK(dict.find("'fortran_order': False") != std::string::npos);
    CHECK(dict.find("'shape': (" + std::to_string(rows) + ", " + std::to_string(cols) + ")") != std::string::npos);
    REQUIRE(b.size() == data + 4 * v.size());
    for (size_t i = 0; i < v.size(); ++i) {
      uint32_t x = 0;
      for (int k = 0; k < 4; ++k) x |= uint32_t(uint8_t(b[data + 4 * i + k])) << (8 * k);
      REQUIRE(x == v[i]);
    }
  }
  CHECK_THROWS_AS(encode_npy_u32(std::vector<uint32_t>(5), 2, 3), InternalError);
}

TEST_CASE("heatmap file names keep letters digits - and _ of scene tree and layout", "[heatmap]") {
  CHECK(heatmap_stem("cgal:bunny00", "median", "bvh2") == "cgal_bunny00.median.bvh2");
  CHECK(heatmap_stem("proc:grid:n=20@scale=2", "binned_sah+treelet", "bvh8:collapse=greedy") ==
        "proc_grid_n_20_scale_2.binned_sah_treelet.bvh8_collapse_greedy");
  CHECK(heatmap_stem("a.b/c", "x y", "bvh4") == "a_b_c.x_y.bvh4");
}

TEST_CASE("heatmap files of another source are refused and the same source passes", "[heatmap]") {
  const std::string d = test::scratch_dir("heatmap_source");
  const HeatmapSpec spec{d, "median", "trees/median.bvh", "--heatmap", ""};
  const HeatmapSource src{"cgal:bunny00", "00ff", "file:trees/median.bvh", "trees/median.bvh", "bvh2", "framed", 64, 64};
  check_heatmap_source(spec, src);  // nothing there yet
  // The fields write_heatmaps writes that say where a heatmap came from.
  const Json side = {{"schema", kHeatmapSchema},
                     {"scene", {{"name", "cgal:bunny00"}, {"hash", "00ff"}}},
                     {"label", "median"},
                     {"pipeline", "file:trees/median.bvh"},
                     {"tree", "trees/median.bvh"},
                     {"layout", "bvh2"},
                     {"camera", {{"name", "framed"}, {"width", 64}, {"height", 64}}},
                     {"width", 64},
                     {"height", 64}};
  write_json(d + "/" + heatmap_stem(src.scene, spec.label, src.layout) + ".tri_tests.json", side);
  check_heatmap_source(spec, src);
  HeatmapSource unknown_hash = src;  // eval's check before the scene loads
  unknown_hash.scene_hash.clear();
  check_heatmap_source(spec, unknown_hash);

  auto refused = [&](const HeatmapSource& other, const std::string& what,
                     const std::string& file = "cgal_bunny00.median.bvh2.tri_tests.json") {
    INFO(what);
    try {
      check_heatmap_source(spec, other);
      FAIL("not refused");
    } catch (const InputError& e) {
      const std::string m = e.what();
      CHECK(m.find(d + "/" + file) != std::string::npos);
      CHECK(m.find(what) != std::string::npos);
      CHECK(m.find("choose another --heatmap directory or remove") != std::string::npos);
      CHECK(m.find('\n') == std::string::npos);
    }
  };
  HeatmapSource s = src;
  s.tree = "other/median.bvh";
  s.pipeline = "file:other/median.bvh";
  refused(s, "tree file trees/median.bvh there, other/median.bvh now");
  s = src;
  s.camera = "legacy";
  refused(s, "camera framed there, legacy now");
  s = src;
  s.width = s.height = 32;
  refused(s, "resolution 64x64 there, 32x32 now");
  s = src;
  s.scene_hash = "0100";
  refused(s, "scene hash 00ff there, 0100 now");
  s = src;
  s.tree.clear();  // a pipeline's tree of `bvhlab run` where eval's tree file was
  s.pipeline = "median";
  refused(s, "tree file trees/median.bvh there, (none) now");
  // Two spellings of one tree file are one source.
  std::filesystem::create_directories(d + "/trees");
  write_file_atomic(d + "/trees/median.bvh", "x");
  const std::string cwd = std::filesystem::current_path().string();
  std::filesystem::current_path(d);
  s = src;
  s.tree = "./trees/median.bvh";
  CHECK_NOTHROW(check_heatmap_source(spec, s));
  std::filesystem::current_path(cwd);
  // A file of that name that is no sidecar of ours is not overwritten either.
  write_json(d + "/cgal_bunny00.median.bvh2.node_tests.json", Json{{"schema", "other"}});
  refused(src, "is not a bvhlab.heatmap/1 sidecar", "cgal_bunny00.median.bvh2.node_tests.json");
}

}  // namespace test_heatmap_cases
