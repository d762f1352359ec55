// STL (3D Systems' stereolithography format), ASCII and binary, read here: OpenMesh's
// reader merges vertices and drops triangles whose merged vertices coincide, which
// renumbers triangles and loses degenerate ones (and its vertex map has no strict
// weak order once a NaN is in it). Here every facet is a triangle of the soup, in
// file order, as stored.
#include <cstring>
#include <string_view>

#include "datasets/mesh_detail.hpp"

namespace bvhlab::mesh_detail {

// STL. Binary when the size is exactly 84 + 50 x (the count at byte 80), as
// OpenMesh and most tools decide; otherwise ASCII, which must start with "solid".

Scene read_stl(const std::string& path, const std::string& data) {
  Scene s;
  if (data.size() >= 84) {
    uint32_t n = 0;
    for (int k = 0; k < 4; ++k) n |= uint32_t(static_cast<unsigned char>(data[80 + k])) << (8 * k);
    if (84 + 50 * uint64_t(n) == data.size()) {
      s.triangles.resize(n);
      auto f32 = [&](size_t off) {
        uint32_t bits = 0;
        for (int k = 0; k < 4; ++k) bits |= uint32_t(static_cast<unsigned char>(data[off + k])) << (8 * k);
        float f;
        std::memcpy(&f, &bits, 4);
        return f;
      };
      for (uint32_t i = 0; i < n; ++i) {
        size_t o = 84 + 50 * size_t(i) + 12;  // skip the facet normal
        Triangle& t = s.triangles[i];
        for (int v = 0; v < 3; ++v) {
          Vec3& p = v == 0 ? t.v0 : (v == 1 ? t.v1 : t.v2);
          p = {f32(o + 12 * v), f32(o + 12 * v + 4), f32(o + 12 * v + 8)};
        }
      }
      return s;
    }
  }
  auto tok = split_ws(std::string_view(data).substr(0, 4096));
  if (tok.empty() || lower(tok[0]) != "solid" || has_nul(data))
    fail(path, "is neither binary STL (size " + std::to_string(data.size()) +
                   " is not 84 + 50 x its triangle count) nor ASCII STL (no leading 'solid')");
  std::vector<Vec3> loop;
  bool in_loop = false;
  tok = split_ws(data);
  for (size_t i = 0; i < tok.size(); ++i) {
    std::string w = lower(tok[i]);
    if (w == "outer") {
      if (in_loop) fail(path, "'outer loop' inside another loop");
      in_loop = true;
      loop.clear();
    } else if (w == "vertex") {
      Vec3 p;
      if (!in_loop || i + 3 >= tok.size() || !parse_float(tok[i + 1], p.x) || !parse_float(tok[i + 2], p.y) ||
          !parse_float(tok[i + 3], p.z))
        fail(path, "malformed 'vertex' record in facet " + std::to_string(s.triangles.size()));
      loop.push_back(p);
      i += 3;
    } else if (w == "endloop") {
      if (!in_loop || loop.size() < 3)
        fail(path, "facet " + std::to_string(s.triangles.size()) + " has fewer than 3 vertices");
      for (size_t k = 1; k + 1 < loop.size(); ++k) s.triangles.push_back({loop[0], loop[k], loop[k + 1]});
      in_loop = false;
    }
  }
  if (in_loop) fail(path, "is truncated inside facet " + std::to_string(s.triangles.size()));
  return s;
}

}  // namespace bvhlab::mesh_detail
