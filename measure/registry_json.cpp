// `bvhlab builders --json` (bvhlab.builders/1), shared by the CLI and the Python module's
// builders(): the registry's stages, and the layouts beside them.
#include "builders/builder.hpp"
#include "builders/collapse_wide.hpp"
#include "measure/measure.hpp"

namespace bvhlab {
namespace {

// Beside "stages", not among them: a layout is no stage of a pipeline, and readers of
// "stages" (plot/bvhlab_plot) take every entry for one.
Json layouts_json() {
  Json all = Json::array();
  for (const LayoutInfo& l : layout_infos()) {
    Json params = Json::array();
    for (const ParamInfo& p : l.params)
      params.push_back({{"name", p.name}, {"type", p.type == ParamType::Integer ? "integer"
                                                   : p.type == ParamType::Number ? "number"
                                                                                 : "choice"},
                        {"default", p.default_text}, {"range", p.range_text()}, {"help", p.help}});
    all.push_back({{"name", l.name},
                   {"kind", "layout"},
                   {"width", Layout::parse(l.name).config.width},
                   {"summary", l.summary},
                   {"params", params}});
  }
  return all;
}

}  // namespace

Json builders_json() {
  Json j = Registry::instance().to_json();
  j["layouts"] = layouts_json();
  return j;
}

}  // namespace bvhlab
