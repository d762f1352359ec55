// Mesh files as triangle soups (docs/scenes.md): .off .obj .ply .stl .om.
//
// load_mesh_file picks the reader by extension, one file per format:
//   datasets/mesh_off.cpp  text OFF parsed here, binary OFF checked then read by OpenMesh
//   datasets/mesh_obj.cpp  OBJ parsed here
//   datasets/mesh_ply.cpp  header checked for all; ASCII bodies parsed here, binary by OpenMesh
//   datasets/mesh_stl.cpp  ASCII and binary STL parsed here
//   datasets/mesh_om.cpp   .om through OpenMesh's PolyMesh
// and datasets/mesh_openmesh.cpp runs OpenMesh's readers in an isolated child. This
// file holds what they share (datasets/mesh_detail.hpp): whole-file reading, number
// parsing, the fan. Every file is checked before a reader sees it (size, header
// counts against the file size, index ranges afterwards), so a garbage file is one
// InputError line, never a huge allocation, an OpenMesh message, an assert or a hang.
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <charconv>
#include <cstring>
#include <fstream>
#include <limits>
#include <string_view>

#include "core/error.hpp"
#include "datasets/detail.hpp"
#include "datasets/mesh_detail.hpp"
#include "datasets/scenes.hpp"

namespace bvhlab {

namespace mesh_detail {

[[noreturn]] void fail(const std::string& path, const std::string& what) {
  throw InputError(path + ": " + what);
}

bool has_nul(std::string_view data) {
  return data.substr(0, std::min<size_t>(data.size(), 1 << 16)).find('\0') != std::string_view::npos;
}

bool parse_double(std::string_view tok, double& out) {
  if (!tok.empty() && tok.front() == '+') tok.remove_prefix(1);
  if (tok.empty()) return false;
  auto [p, ec] = std::from_chars(tok.data(), tok.data() + tok.size(), out);
  if (p != tok.data() + tok.size()) return false;
  if (ec == std::errc::result_out_of_range) {  // from_chars leaves `out` alone
    const bool neg = tok.front() == '-';
    const size_t e = tok.find_first_of("eE");
    const std::string_view mantissa = tok.substr(0, e);
    const std::string_view int_part = mantissa.substr(0, mantissa.find('.'));
    const bool tiny = e != std::string_view::npos ? (e + 1 < tok.size() && tok[e + 1] == '-')
                                                  : int_part.find_first_not_of("-0") == std::string_view::npos;
    const double inf = std::numeric_limits<double>::infinity();
    out = tiny ? (neg ? -0.0 : 0.0) : (neg ? -inf : inf);
    return true;
  }
  return ec == std::errc();
}

bool parse_float(std::string_view tok, float& out) {
  if (!tok.empty() && tok.front() == '+') tok.remove_prefix(1);
  if (tok.empty()) return false;
  auto [p, ec] = std::from_chars(tok.data(), tok.data() + tok.size(), out);
  if (ec == std::errc::result_out_of_range) {
    double d = 0;
    if (!parse_double(tok, d)) return false;
    out = static_cast<float>(d);
    return true;
  }
  return ec == std::errc() && p == tok.data() + tok.size();
}

bool parse_u64(std::string_view tok, uint64_t& out) {
  if (tok.empty()) return false;
  auto [p, ec] = std::from_chars(tok.data(), tok.data() + tok.size(), out);
  return ec == std::errc() && p == tok.data() + tok.size();
}

std::vector<std::string_view> split_ws(std::string_view line) {
  std::vector<std::string_view> out;
  size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && std::isspace(static_cast<unsigned char>(line[i]))) ++i;
    size_t j = i;
    while (j < line.size() && !std::isspace(static_cast<unsigned char>(line[j]))) ++j;
    if (j > i) out.push_back(line.substr(i, j - i));
    i = j;
  }
  return out;
}

std::string lower(std::string_view s) {
  std::string r(s);
  for (char& c : r) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return r;
}

void fan(const std::vector<Vec3>& pts, const uint32_t* idx, size_t n, std::vector<Triangle>& out) {
  for (size_t i = 1; i + 1 < n; ++i) out.push_back({pts[idx[0]], pts[idx[i]], pts[idx[i + 1]]});
}

std::string fan_polygons(const std::vector<Vec3>& pts, const std::vector<uint32_t>& indices,
                         const std::vector<uint32_t>& starts, std::vector<Triangle>& out) {
  for (uint32_t i : indices)
    if (i >= pts.size())
      return "a face refers to vertex " + std::to_string(i) + " but there are only " + std::to_string(pts.size());
  out.clear();
  // Exact: a polygon of n corners fans into n - 2 triangles (callers pass only n >= 3).
  out.reserve(indices.size() >= 2 * starts.size() ? indices.size() - 2 * starts.size() : 0);
  for (size_t f = 0; f < starts.size(); ++f) {
    const size_t b = starts[f], e = f + 1 < starts.size() ? starts[f + 1] : indices.size();
    fan(pts, indices.data() + b, e - b, out);
  }
  return {};
}

namespace {

// After check_mesh_path: a readable regular file.
std::string read_whole_file(const std::string& path) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) fail(path, std::string("cannot open: ") + std::strerror(errno));
  std::ifstream in(path, std::ios::binary);
  if (!in) fail(path, std::string("cannot read: ") + std::strerror(errno));
  std::string data;
  data.resize(static_cast<size_t>(st.st_size));
  in.read(data.data(), static_cast<std::streamsize>(data.size()));
  if (static_cast<size_t>(in.gcount()) != data.size()) fail(path, "cannot read: short read");
  if (data.empty()) fail(path, "is empty");
  return data;
}

}  // namespace

}  // namespace mesh_detail

namespace detail {

void check_mesh_path(const std::string& path) {
  using mesh_detail::fail;
  const std::string ext = lower_extension(path);
  if (ext != ".off" && ext != ".obj" && ext != ".ply" && ext != ".stl" && ext != ".om")
    fail(path, "unknown scene extension '" + ext + "' (valid: .off .obj .ply .stl .om, cgal:NAME, proc:NAME)");
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) fail(path, std::string("cannot open: ") + std::strerror(errno));
  if (S_ISDIR(st.st_mode)) fail(path, "is a directory, not a mesh file");
  if (!S_ISREG(st.st_mode)) fail(path, "is not a regular file");
  if (::access(path.c_str(), R_OK) != 0) fail(path, std::string("cannot read: ") + std::strerror(errno));
}

std::string lower_extension(const std::string& path) {
  size_t slash = path.find_last_of('/');
  size_t dot = path.find_last_of('.');
  if (dot == std::string::npos || (slash != std::string::npos && dot < slash)) return {};
  return mesh_detail::lower(std::string_view(path).substr(dot));
}
}  // namespace detail

Scene load_mesh_file(const std::string& path) {
  using namespace mesh_detail;
  detail::check_mesh_path(path);
  const std::string ext = detail::lower_extension(path);
  const std::string data = read_whole_file(path);
  Scene s;
  if (ext == ".off") s = read_off(path, data);
  else if (ext == ".stl") s = read_stl(path, data);
  else if (ext == ".obj") s = read_obj(path, data);
  else if (ext == ".ply") s = read_ply(path, data);
  else s = read_om(path, data);
  if (s.triangles.empty()) fail(path, "has no faces");
  if (s.triangles.size() > UINT32_MAX) fail(path, "has more than 2^32 triangles");
  s.name = path;
  s.classify();
  return s;
}

}  // namespace bvhlab
