// Traversal-cost heatmaps: for every pixel of the primary camera, how many node (box)
// tests, triangle tests and both together its one ray cost — the picture BVH papers
// show to say where a tree is bad (Stich, Friedrich, Dietrich 2009, "Spatial Splits in
// Bounding Volume Hierarchies", Fig. 1). docs/evaluation.md ("Heatmaps") documents the
// files; experiments/plot.py draws them.
//
// Per (scene, tree, layout) and quantity, DIR/STEM.QUANTITY.{npy,json,png}, STEM =
// SCENE.LABEL.LAYOUT with every character other than a letter, digit, '-' or '_' made
// '_': the raw counts (NPY 1.0, little-endian uint32 '<u4', shape (height, width),
// row 0 the top of the image, row-major: the primary rays' own order), a sidecar
// (bvhlab.heatmap/1) with all that `bvhlab plot` needs, and a PNG with a colour bar.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "experiments/report.hpp"
#include "traversal/traverse.hpp"

namespace bvhlab {

inline constexpr const char* kHeatmapSchema = "bvhlab.heatmap/1";

struct HeatmapSpec {
  std::string dir;    // empty: no heatmaps
  std::string label;  // names the tree in file names and charts: a tree file's stem, or the pipeline
  std::string tree;   // the tree file the tree was read from; empty for a tree built in this run
};

// "node_tests", "tri_tests", "total_tests" (their sum), in that order.
const std::vector<std::string>& heatmap_quantities();

// NPY format 1.0 of a C-order (rows, cols) array of little-endian uint32 ('<u4').
std::string encode_npy_u32(std::span<const uint32_t> values, uint32_t rows, uint32_t cols);

// SCENE.LABEL.LAYOUT, each part with anything but [A-Za-z0-9_-] turned into '_'.
std::string heatmap_stem(const std::string& scene, const std::string& label, const std::string& layout);

// Writes the heatmaps of `counters` (the primary rays, in ray order) for the result `j`
// (its scene, pipeline, layout, rays.primary.kernel and .camera) into spec.dir, then
// draws their PNGs through experiments/plot.py. `layout` is the layout as the user
// wrote it. Returns the sidecar paths. InputError when the counters do not fill the
// camera's image (a scene with no included triangles has no primary rays) or the
// script fails.
std::vector<std::string> write_heatmaps(const HeatmapSpec& spec, const Json& j, const std::string& layout,
                                        std::span<const RayCounters> counters);

}  // namespace bvhlab
