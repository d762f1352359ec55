// `bvhlab builders --json` (bvhlab.builders/1), shared by the CLI and the Python module's
// builders(): the registry's stages, the layout registry's layouts beside them, and the
// ray-set table.
#include "builders/builder.hpp"
#include "layouts/layout.hpp"
#include "measure/measure.hpp"
#include "traversal/rays.hpp"

namespace bvhlab {

Json builders_json() {
  Json j = Registry::instance().to_json();
  // Beside "stages", not among them: a layout is no stage of a pipeline, and readers of
  // "stages" (plot/bvhlab_plot) take every entry for one.
  j["layouts"] = LayoutRegistry::instance().to_json();
  // The ray-set table (traversal/rays.hpp), which plot orders its ray sets by.
  Json sets = Json::array();
  for (const RaySetInfo& r : ray_set_table())
    sets.push_back({{"name", r.name},
                    {"query", query_name(r.query)},
                    {"needs_primary_hits", r.needs_primary_hits},
                    {"uses_camera", r.uses_camera},
                    {"order", r.order}});
  j["ray_sets"] = std::move(sets);
  return j;
}

}  // namespace bvhlab
