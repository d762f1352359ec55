// `bvhlab export SCENE --out FILE`: the scene's triangles in bvhlab's order, for
// builders outside bvhlab whose trees should index the same triangles.
#include <iostream>
#include <memory>

#include "datasets/scenes.hpp"
#include "cli/common.hpp"

namespace bvhlab::cli {

void add_export(Commands& c) {
  struct Opts {
    std::string scene, out;
    bool quiet = false;
  };
  auto o = std::make_shared<Opts>();
  Command& cmd =
      c.add_with_scene("export", "write a scene's triangles in bvhlab's order (.off or .obj; docs/tree-format.md)", o->scene);
  cmd.app->add_option("--out", o->out, "the file to write: .off or .obj")->required();
  add_quiet(cmd.app, o->quiet, "no line on stdout");
  cmd.run = [o] {
    check_output_file(o->out, "--out", false);
    const Scene s = load_scene(o->scene, o->quiet);
    export_scene(s, o->out);
    if (!o->quiet)
      std::cout << o->out << ": " << s.triangle_count() << " triangles of " << s.name << " (hash "
                << hash_hex(scene_hash(s)) << ")\n";
    return 0;
  };
}

}  // namespace bvhlab::cli
