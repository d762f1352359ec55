// OBJ (Wavefront), through OpenMesh's reader into the soup importer
// (datasets/mesh_openmesh.cpp); every group and object is merged in file order.
#include <string>

#include "datasets/mesh_detail.hpp"

namespace bvhlab::mesh_detail {
namespace {

// OBJ vertex lines whose coordinates OpenMesh's reader cannot extract (nan, inf,
// junk) are skipped by it without a word, which shifts every later index.
size_t count_obj_vertex_lines(const std::string& data) {
  size_t n = 0;
  for (size_t pos = 0; pos < data.size();) {
    size_t b = data.find_first_not_of(" \t", pos);
    if (b != std::string::npos && b + 1 < data.size() && data[b] == 'v' && (data[b + 1] == ' ' || data[b + 1] == '\t'))
      ++n;
    size_t e = data.find('\n', pos);
    if (e == std::string::npos) break;
    pos = e + 1;
  }
  return n;
}

}  // namespace

Scene read_obj(const std::string& path, const std::string& data) {
  if (has_nul(data)) fail(path, "contains binary data, not a text OBJ");
  ReadResult r = read_with_openmesh(path, data.size());
  if (size_t lines = count_obj_vertex_lines(data); lines != r.vertices)
    fail(path, std::to_string(lines - r.vertices) + " of its " + std::to_string(lines) +
                   " 'v' lines have coordinates that are not three finite numbers OpenMesh can read");
  Scene s;
  s.triangles = std::move(r.triangles);
  return s;
}

}  // namespace bvhlab::mesh_detail
