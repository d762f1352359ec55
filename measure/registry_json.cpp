// `bvhlab builders --json` (bvhlab.builders/1), shared by the CLI and the Python module's
// builders(): the registry's stages, and the layout registry's layouts beside them.
#include "builders/builder.hpp"
#include "layouts/layout.hpp"
#include "measure/measure.hpp"

namespace bvhlab {

Json builders_json() {
  Json j = Registry::instance().to_json();
  // Beside "stages", not among them: a layout is no stage of a pipeline, and readers of
  // "stages" (plot/bvhlab_plot) take every entry for one.
  j["layouts"] = LayoutRegistry::instance().to_json();
  return j;
}

}  // namespace bvhlab
