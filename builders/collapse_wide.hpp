// Layouts (docs/layouts.md): the binary tree as stored (bvh2), or a 4- or 8-wide tree
// derived from it by a deterministic collapse (builders/collapse_wide.cpp):
//   collapse=greedy  open the inner child of largest surface area until the node is full
//                    (Wald, Benthin, Boulos 2008; Embree's BVH4/BVH8 builders); the
//                    binary leaves stay leaves;
//   collapse=sah     the SAH-optimal collapse by dynamic programming over the binary tree
//                    (Ylitie, Karras, Laine 2017, section 4.1), which may also merge a
//                    subtree of up to max_leaf_size triangles into one leaf. A leaf
//                    costs ci per pack of `pack` triangles it starts (the SIMD kernels
//                    test four at once, so 1..4 triangles cost the same); pack=1 is the
//                    paper's cost per triangle.
// The text form is `NAME[:k=v,...]`, read by the same parameter parser as the stages
// of a pipeline (core/params.hpp). embree4 / embree8 are not collapses: Embree builds
// its own 4- or 8-wide tree from the scene (rtcBuildBVH with that branching factor,
// builders/embree.hpp), whatever the pipeline built, as the reference wide tree.
#pragma once

#include <string>
#include <variant>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/embree_limits.hpp"
#include "core/executor.hpp"
#include "core/params.hpp"
#include "core/tree.hpp"
#include "core/wide_tree.hpp"

namespace bvhlab {

struct LayoutConfig {
  uint32_t width = 2;                 // 2 (the binary tree), 4 or 8
  Collapse collapse = Collapse::Sah;  // ignored for width 2
  uint32_t max_leaf_size = 8;         // sah: the largest leaf a merge may make
  uint32_t pack = 4;                  // leaves start at multiples of this; sah: a leaf costs ci per started pack
  float ct = 1.f;                     // sah: cost of a wide-node visit
  float ci = 1.f;                     // sah: cost of one triangle test
  EmbreeQuality quality = EmbreeQuality::Medium;  // embree4 / embree8 (collapse Embree)
};

struct Layout {
  std::string name;  // bvh2, bvh4, bvh8, embree4, embree8
  LayoutConfig config;
  nlohmann::ordered_json resolved;  // {"name": "bvh4", "collapse": "sah", ...}: every key with its value

  // Parses `NAME[:k=v,...]`; InputError naming the layout and key on anything unknown.
  static Layout parse(const std::string& text);
  std::string text() const;  // the canonical text, every key spelled out
};

// Every layout with its parameters (for `bvhlab builders`).
struct LayoutInfo {
  std::string name;
  std::string summary;
  std::vector<ParamInfo> params;
};
const std::vector<LayoutInfo>& layout_infos();

// The typed API: the collapse of `tree` (any builder's, spatial splits included) to
// width W. Deterministic: the same tree gives the same wide tree, bytes and all, at any
// thread count (the plan is a serial walk; only writing the planned nodes is parallel).
// An empty tree gives an empty wide tree. Without an executor: one thread.
template <int W>
WideTree<W> collapse_wide(const Tree& tree, const LayoutConfig& cfg, Executor& exec);
template <int W>
WideTree<W> collapse_wide(const Tree& tree, const LayoutConfig& cfg);

using AnyWideTree = std::variant<WideTree<4>, WideTree<8>>;
AnyWideTree collapse_any(const Tree& tree, const LayoutConfig& cfg, Executor& exec);  // cfg.width 4 or 8

}  // namespace bvhlab
