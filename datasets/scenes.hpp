// Scene loading (docs/scenes.md): mesh files (datasets/mesh_file.cpp), `cgal:NAME` meshes from
// Debian's libcgal-demo, `proc:NAME[:k=v,...]` procedural scenes, and the `@subdiv=K`
// / `@lod=R` modifiers. Every failure is an InputError whose one line names the input.
#pragma once

#include <string>
#include <vector>

#include "core/scene.hpp"

namespace bvhlab {

// Loads any scene argument. Non-finite triangles are kept and marked excluded
// (scene.excluded); a warning naming the count goes to stderr unless quiet.
Scene load_scene(const std::string& arg, bool quiet = false);

// Only the file forms (.off .obj .ply .stl .om).
Scene load_mesh_file(const std::string& path);

// Every check that needs no loading: modifiers and their values, the file's extension
// and that it is a readable regular file, the cgal: name, the proc: name and
// parameters. Throws the InputError load_scene would; experiments call it for every
// scene before the first measurement.
void resolve_scene(const std::string& arg);

// Writes every triangle of `scene` (excluded ones too, as nan/inf) to `path` (.off or
// .obj) as a soup in bvhlab's order: loading the file gives the same scene hash.
void export_scene(const Scene& scene, const std::string& path);

struct SceneDescription {
  std::string name;     // e.g. "cgal:bunny00" or "proc:grid"
  std::string summary;  // what it is, parameters and defaults
};
std::vector<SceneDescription> builtin_scenes();

// The real meshes every builder is tested and benchmarked on.
std::vector<std::string> default_scenes();

// Where the libcgal-demo meshes are extracted: $BVHLAB_CACHE_DIR, else
// $XDG_CACHE_HOME/bvhlab, else ~/.cache/bvhlab, else (no HOME) /tmp/bvhlab-cache.
std::string cache_dir();

}  // namespace bvhlab
