// `bvhlab builders`: every builder and pass with its parameters and defaults.
#include <iomanip>
#include <iostream>

#include "builders/builder.hpp"
#include "experiments/cli/common.hpp"

namespace bvhlab::cli {

void add_builders(Commands& c) {
  Command& cmd = c.add("builders", "every builder and pass, with its parameters and defaults");
  cmd.run = [] {
    for (const RegistryEntry& e : Registry::instance().entries()) {
      std::cout << (e.is_pass ? "pass    " : "builder ") << e.name << "\n    " << e.summary << "\n";
      for (const ParamSpec& p : e.params)
        std::cout << "    " << std::left << std::setw(16) << p.name << " default " << std::setw(8) << p.default_value
                  << " range " << std::setw(16) << p.range << " " << p.doc << "\n";
    }
    return 0;
  };
}

}  // namespace bvhlab::cli
