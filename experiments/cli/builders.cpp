// `bvhlab builders [--json]`: every builder and pass with its parameters, defaults,
// ranges and properties, from the one registry.
#include <iomanip>
#include <iostream>

#include "builders/builder.hpp"
#include "experiments/cli/common.hpp"
#include "experiments/report.hpp"

namespace bvhlab::cli {

namespace {

int print_builders(bool json) {
  if (json) {
    write_json("-", Registry::instance().to_json());
    return 0;
  }
  for (const RegistryEntry& e : Registry::instance().entries()) {
    std::cout << (e.is_pass() ? "pass    " : "builder ") << e.name << "\n    " << e.summary << "\n";
    for (const ParamInfo& p : e.params)
      std::cout << "    " << std::left << std::setw(16) << p.name << " default " << std::setw(8) << p.default_text
                << " range " << std::setw(16) << p.range_text() << " " << p.help << "\n";
  }
  return 0;
}

}  // namespace

void add_builders(Commands& c) {
  c.add_with_flag("builders", "every builder and pass, with its parameters and defaults", "--json",
                  "as JSON (bvhlab.builders/1): kinds, properties, typed parameters", print_builders);
}

}  // namespace bvhlab::cli
