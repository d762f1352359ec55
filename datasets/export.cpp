// Writing a scene's triangles as a soup in bvhlab's order (bvhlab export): triangle i
// of the file is triangle i of the scene, with three vertices of its own, so a tree
// that an outside builder makes over the file's triangles is a tree over this scene's.
// Coordinates are written with 9 significant digits, which reads back to the same
// float, so the file loads to the same scene hash; a non-finite vertex is written as
// nan or inf, and reads back as the same excluded triangle.
#include <cmath>
#include <cstdio>
#include <string>

#include "core/error.hpp"
#include "core/tree_io.hpp"
#include "datasets/detail.hpp"
#include "datasets/scenes.hpp"

namespace bvhlab {
namespace {

void put(std::string& out, float x) {
  char buf[32];
  if (std::isnan(x)) std::snprintf(buf, sizeof buf, "nan");
  else if (std::isinf(x)) std::snprintf(buf, sizeof buf, x > 0 ? "inf" : "-inf");
  else std::snprintf(buf, sizeof buf, "%.9g", double(x));
  out += buf;
}

void put_vertex(std::string& out, const char* prefix, const Vec3& v) {
  out += prefix;
  put(out, v.x);
  out += ' ';
  put(out, v.y);
  out += ' ';
  put(out, v.z);
  out += '\n';
}

}  // namespace

void export_scene(const Scene& scene, const std::string& path) {
  const std::string ext = detail::lower_extension(path);
  if (ext != ".off" && ext != ".obj")
    throw InputError(path + ": bvhlab export writes .off or .obj, not '" + ext + "'");
  if (scene.triangles.empty()) throw InputError(scene.name + ": has no triangles to write");
  const size_t n = scene.triangles.size();
  std::string out;
  out.reserve(n * 3 * 40);
  if (ext == ".off") out += "OFF\n" + std::to_string(3 * n) + " " + std::to_string(n) + " 0\n";
  else out += "# " + scene.name + ": " + std::to_string(n) + " triangles in bvhlab's order (bvhlab export)\n";
  const char* prefix = ext == ".off" ? "" : "v ";
  for (const Triangle& t : scene.triangles)
    for (const Vec3* v : {&t.v0, &t.v1, &t.v2}) put_vertex(out, prefix, *v);
  for (size_t i = 0; i < n; ++i) {
    if (ext == ".off") out += "3 " + std::to_string(3 * i) + " " + std::to_string(3 * i + 1) + " " + std::to_string(3 * i + 2) + "\n";
    else out += "f " + std::to_string(3 * i + 1) + " " + std::to_string(3 * i + 2) + " " + std::to_string(3 * i + 3) + "\n";
  }
  write_file_atomic(path, out);
}

}  // namespace bvhlab
