// Traversal-cost heatmaps: for every pixel of the primary camera, how many node (box)
// tests, triangle tests and both together its one ray cost — the picture BVH papers
// show to say where a tree is bad (Stich, Friedrich, Dietrich 2009, "Spatial Splits in
// Bounding Volume Hierarchies", Fig. 1). docs/evaluation.md ("Heatmaps") documents the
// files; plot/plot.py draws them.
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

#include "measure/report.hpp"
#include "traversal/traverse.hpp"

namespace bvhlab {

inline constexpr const char* kHeatmapSchema = "bvhlab.heatmap/1";

struct HeatmapSpec {
  std::string dir;    // empty: no heatmaps
  std::string label;  // names the tree in file names and charts: a tree file's stem, or the pipeline
  std::string tree;   // the tree file the tree was read from; empty for a tree built in this run
  std::string option = "--heatmap";  // the option that named dir, for messages ("--out" for bvhlab run)
  // What asked for the heatmaps, for messages about having none ("heatmaps", the
  // experiment's field, for bvhlab run); empty: `option`, which did both.
  std::string asked_by;
};

// "node_tests", "tri_tests", "total_tests" (their sum), in that order.
const std::vector<std::string>& heatmap_quantities();

// NPY format 1.0 of a C-order (rows, cols) array of little-endian uint32 ('<u4').
std::string encode_npy_u32(std::span<const uint32_t> values, uint32_t rows, uint32_t cols);

// SCENE.LABEL.LAYOUT, each part with anything but [A-Za-z0-9_-] turned into '_'.
std::string heatmap_stem(const std::string& scene, const std::string& label, const std::string& layout);

// What a heatmap is of. Its file name holds the scene, the label and the layout only,
// so two sources that differ elsewhere (the tree file's folder, the camera, the
// resolution, the scene file's content) would write the same files.
struct HeatmapSource {
  std::string scene;
  std::string scene_hash;  // empty: not known yet (the scene not loaded), not compared
  std::string pipeline;
  std::string tree;        // the tree file as given; empty for a tree built in this run
  std::string layout;      // as the user wrote it
  std::string camera;      // the camera's name (framed, legacy)
  uint32_t width = 0, height = 0;
};

// InputError, one line, when spec.dir already holds a sidecar of src's file name from
// another source: overwriting it would silently replace another tree's (or camera's)
// heatmaps. The same source again passes (its counts are deterministic: the files come
// out the same). spec.option names what to change in the message ("--heatmap", "--out").
// Reads only the sidecars; writes nothing.
void check_heatmap_source(const HeatmapSpec& spec, const HeatmapSource& src);

// A heatmap is of the primary rays, so asking for one asks for them: adds "primary" to
// `rays` (first) where it is missing. Returns whether it did.
bool add_primary_rays(std::vector<std::string>& rays);

// Writes the heatmaps of `counters` (the primary rays, in ray order) for the result `j`
// (its scene, pipeline, layout, rays.primary.kernel and .camera) into spec.dir, then
// draws their PNGs through plot/plot.py. `layout` is the layout as the user
// wrote it. Returns the sidecar paths. InputError when the counters do not fill the
// camera's image (a scene with no included triangles has no primary rays) or the
// script fails.
std::vector<std::string> write_heatmaps(const HeatmapSpec& spec, const Json& j, const std::string& layout,
                                        std::span<const RayCounters> counters);

}  // namespace bvhlab
