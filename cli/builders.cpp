// `bvhlab builders [--json]`: every builder and pass with its parameters, defaults,
// ranges and properties, from the one registry, then the layouts (--layout) with theirs
// from the layout registry; --json adds the ray sets (measure/registry_json.cpp).
#include <iomanip>
#include <iostream>

#include "builders/builder.hpp"
#include "cli/common.hpp"
#include "layouts/layout.hpp"
#include "measure/measure.hpp"
#include "measure/report.hpp"

namespace bvhlab::cli {

namespace {

void print_params(const std::vector<ParamInfo>& params) {
  for (const ParamInfo& p : params)
    std::cout << "    " << std::left << std::setw(16) << p.name << " default " << std::setw(8) << p.default_text
              << " range " << std::setw(16) << p.range_text() << " " << p.help << "\n";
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
  for (const LayoutEntry& l : LayoutRegistry::instance().entries()) {
    std::cout << "layout  " << l.name << "\n    " << l.summary << "\n";
    print_params(l.params);
  }
  return 0;
}

}  // namespace

}  // namespace bvhlab::cli

namespace bvhlab::cli {

void add_builders(Commands& c) {
  c.add_with_flag("builders", "every builder and pass, and every layout, with its parameters and defaults", "--json",
                  "as JSON (bvhlab.builders/1): kinds, properties, typed parameters; layouts under \"layouts\"", print_builders);
}

}  // namespace bvhlab::cli
