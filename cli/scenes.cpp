// `bvhlab scenes`: the built-in scene names.
#include <iomanip>
#include <iostream>

#include "datasets/scenes.hpp"
#include "cli/common.hpp"

namespace bvhlab::cli {

namespace {

int print_scenes(bool defaults_only) {
  if (defaults_only) {
    for (const auto& s : default_scenes()) std::cout << s << "\n";
    return 0;
  }
  std::cout << "Default scenes (tests and benchmarks): ";
  const auto d = default_scenes();
  for (size_t i = 0; i < d.size(); ++i) std::cout << (i ? ", " : "") << d[i];
  std::cout << "\n\nAny scene may take modifiers, applied in order: @subdiv=K (Loop subdivision), @lod=R "
               "(decimation to a fraction R), @scale=S, @translate=T, @twist=A, @wave=A.\n"
               "Files: *.off *.obj *.ply *.stl *.om (docs/scenes.md).\n\n";
  for (const auto& s : builtin_scenes()) std::cout << std::left << std::setw(34) << s.name << " " << s.summary << "\n";
  return 0;
}

}  // namespace

void add_scenes(Commands& c) {
  c.add_with_flag("scenes", "the built-in scene names", "--defaults", "only the default scenes, one per line", print_scenes);
}

}  // namespace bvhlab::cli
