// `bvhlab info SCENE`: triangles, excluded, bounds, hash.
#include <iomanip>
#include <iostream>
#include <memory>

#include "datasets/scenes.hpp"
#include "cli/common.hpp"
#include "measure/report.hpp"

namespace bvhlab::cli {

void add_info(Commands& c) {
  struct Opts {
    std::string scene;
    bool json = false;
  };
  auto o = std::make_shared<Opts>();
  Command& cmd = c.add_with_scene("info", "triangles, excluded, bounds, hash of a scene", o->scene,
                                  "path, cgal:NAME or proc:NAME[:k=v,...], with @modifiers (bvhlab scenes)");
  cmd.app->add_flag("--json", o->json, "print the scene object of the result JSON instead");
  cmd.run = [o] {
    const Scene scene = load_scene(o->scene);
    if (o->json) {
      write_json("-", scene_json(scene));
      return 0;
    }
    const Aabb b = scene.bounds();
    std::cout << "scene     " << scene.name << "\n"
              << "triangles " << scene.triangle_count() << "\n"
              << "excluded  " << scene.excluded.size() << " (non-finite vertices)\n"
              << "hash      " << hash_hex(scene_hash(scene)) << "\n";
    if (b.is_empty()) std::cout << "bounds    (empty)\n";
    else
      std::cout << std::setprecision(7) << "bounds    [" << b.min.x << ", " << b.min.y << ", " << b.min.z << "] .. ["
                << b.max.x << ", " << b.max.y << ", " << b.max.z << "]\n";
    return 0;
  };
}

}  // namespace bvhlab::cli
