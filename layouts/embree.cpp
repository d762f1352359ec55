// embree4 and embree8 (docs/layouts.md): not collapses, but Embree's own 4- or 8-wide
// tree of the scene (rtcBuildBVH with that branching factor, builders/embree.hpp),
// whatever the pipeline built, in bvh4's / bvh8's node layout: the reference wide tree.
#include <string>
#include <utility>
#include <vector>

#include "builders/embree.hpp"
#include "layouts/layout.hpp"

namespace bvhlab {
namespace {

// quality, then max_leaf_size, ct and ci of EmbreeConfig::common (min_leaf_size stays 1).
std::vector<Param<EmbreeConfig>> embree_layout_params() {
  std::vector<Param<EmbreeConfig>> params{choice_param(
      &EmbreeConfig::quality, "quality",
      std::vector<std::pair<std::string, EmbreeQuality>>{
          {"medium", EmbreeQuality::Medium}, {"low", EmbreeQuality::Low}, {"high", EmbreeQuality::High}},
      "rtcBuildBVH's quality: low (Morton), medium (binned SAH), high (with spatial splits)")};
  const std::vector<Param<CommonConfig>> common{
      integer_param(&CommonConfig::max_leaf_size, "max_leaf_size", uint32_t(1), kEmbreeMaxLeafSize,
                    "Embree's largest leaf (its limit is 32)"),
      number_param(&CommonConfig::ct, "ct", 0.f, 1e6f, "Embree's traversal cost"),
      number_param(&CommonConfig::ci, "ci", 1e-6f, 1e6f, "Embree's intersection cost")};
  for (Param<EmbreeConfig>& p : nested_params(&EmbreeConfig::common, common)) params.push_back(std::move(p));
  return params;
}

// Timed as the collapse of the result's layout block: Embree's call and the conversion.
template <int W>
LayoutEntry embree_layout(const char* name, const char* summary, std::vector<std::string> test_variants) {
  LayoutProperties props;
  props.reference = true;
  props.from_scene = true;
  props.test_variants = std::move(test_variants);
  return layout_entry<EmbreeConfig>(
      name, uint32_t(W), summary, embree_layout_params(),
      [](const Tree&, const Scene& scene, const EmbreeConfig& cfg, Executor& exec) -> AnyWideTree {
        WideTree<W> w = build_embree_wide<W>(make_build_input(scene), cfg, exec);
        w.spatial_splits = cfg.quality == EmbreeQuality::High;
        return w;
      },
      [](const EmbreeConfig&) { return std::string("embree"); }, std::move(props));
}

BVHLAB_REGISTER_LAYOUT(embree_layout<4>(
    "embree4", "Embree's own 4-wide tree of the scene (rtcBuildBVH, branching factor 4), in bvh4's node layout",
    {"max_leaf_size=2"}));
BVHLAB_REGISTER_LAYOUT(embree_layout<8>(
    "embree8", "Embree's own 8-wide tree of the scene (rtcBuildBVH, branching factor 8), in bvh8's node layout", {}));

}  // namespace
}  // namespace bvhlab
