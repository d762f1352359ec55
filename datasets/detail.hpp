// Internal pieces of the datasets library, shared between its .cpp files and the
// tests; not part of the public scene API (datasets/scenes.hpp).
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "core/scene.hpp"

namespace bvhlab::detail {

// `proc:NAME[:k=v,...]` without the `proc:` prefix.
Scene make_procedural(const std::string& spec);
// The same checks without generating anything: InputError on a bad name, key or value.
void check_procedural(const std::string& spec);

// One line per procedural scene for builtin_scenes().
struct ProcInfo {
  std::string name;
  std::string summary;
};
std::vector<ProcInfo> procedural_infos();

// Path of the extracted NAME.off, extracting the libcgal-demo mesh set on first use.
std::string cgal_mesh_path(const std::string& name);
// Every NAME of the mesh set (sorted), from the cached extraction or the tarball's listing.
std::vector<std::string> cgal_mesh_names();

// Loop subdivision, `levels` times, through OpenMesh. Every input triangle becomes
// 4^levels triangles: faces OpenMesh cannot connect (complex edges, repeated
// vertices) and non-finite ones are subdivided as separate patches, so a NaN never
// spreads to its neighbours.
Scene loop_subdivide(const Scene& in, int levels);
// The same, through a cache in cache_dir()/subdiv keyed by the input's scene hash,
// triangle count and levels, for results of 2^20 triangles or more (seconds to
// compute, a fraction of a second to read back).
Scene cached_loop_subdivide(const Scene& in, int levels);

// Lowercase extension with the dot (".off"), or "" if none.
std::string lower_extension(const std::string& path);
// InputError unless `path` has a mesh extension and is a readable regular file.
void check_mesh_path(const std::string& path);

// `@twist=A` / `@wave=A` (datasets/deform.cpp): kind "twist" or "wave".
void deform(Scene& s, const std::string& kind, double amount);

}  // namespace bvhlab::detail
