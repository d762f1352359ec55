// `bvhlab builders [--json]`: every builder and pass with its parameters, defaults,
// ranges and properties, from the one registry, then the layouts (--layout) with theirs.
#include <iomanip>
#include <iostream>

#include "builders/builder.hpp"
#include "builders/collapse_wide.hpp"
#include "experiments/cli/common.hpp"
#include "experiments/commands.hpp"
#include "experiments/report.hpp"

namespace bvhlab::cli {

namespace {

void print_params(const std::vector<ParamInfo>& params) {
  for (const ParamInfo& p : params)
    std::cout << "    " << std::left << std::setw(16) << p.name << " default " << std::setw(8) << p.default_text
              << " range " << std::setw(16) << p.range_text() << " " << p.help << "\n";
}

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

int print_builders(bool json) {
  if (json) {
    write_json("-", builders_json());
    return 0;
  }
  for (const RegistryEntry& e : Registry::instance().entries()) {
    std::cout << (e.is_pass() ? "pass    " : "builder ") << e.name << "\n    " << e.summary << "\n";
    print_params(e.params);
  }
  for (const LayoutInfo& l : layout_infos()) {
    std::cout << "layout  " << l.name << "\n    " << l.summary << "\n";
    print_params(l.params);
  }
  return 0;
}

}  // namespace

}  // namespace bvhlab::cli

namespace bvhlab {

Json builders_json() {
  Json j = Registry::instance().to_json();
  j["layouts"] = cli::layouts_json();
  return j;
}

}  // namespace bvhlab

namespace bvhlab::cli {

void add_builders(Commands& c) {
  c.add_with_flag("builders", "every builder and pass, and every layout, with its parameters and defaults", "--json",
                  "as JSON (bvhlab.builders/1): kinds, properties, typed parameters; layouts under \"layouts\"", print_builders);
}

}  // namespace bvhlab::cli
