// The heatmap files' own parts (experiments/heatmap.hpp); tests/check_heatmaps.py reads
// whole heatmaps back with numpy.
#include <catch2/catch.hpp>

#include <cstdint>
#include <string>
#include <vector>

#include "core/error.hpp"
#include "experiments/heatmap.hpp"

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
