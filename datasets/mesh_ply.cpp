// PLY (Turk 1994; the format as Paul Bourke's page and rply document it). The header
// is parsed and checked here for every PLY, since OpenMesh trusts its counts and
// loops for ever on a format line it cannot read (`format binary_little_endian
// nan`). Binary bodies then go to OpenMesh. ASCII bodies are read here: OpenMesh's
// ASCII reader loops for ever on some garbage, reads a truncated last face as a
// whole one (inventing its missing index), and stops at a `nan` coordinate, loading
// zero faces.
#include <algorithm>
#include <cctype>
#include <charconv>
#include <iterator>
#include <sstream>
#include <string_view>

#include "datasets/mesh_detail.hpp"

namespace bvhlab::mesh_detail {
namespace {

struct PlyProperty {
  bool list = false;
  std::string type;        // scalar type, or a list's item type
  std::string count_type;  // a list's count type
  std::string name;
};

struct PlyElement {
  std::string name;
  uint64_t count = 0;
  std::vector<PlyProperty> props;
};

struct PlyHeader {
  std::string format;  // ascii, binary_little_endian, binary_big_endian
  std::vector<PlyElement> elements;
  size_t body = 0;  // offset of the first byte after the end_header line
};

bool ply_type(std::string_view t) {
  static const char* const types[] = {"char",  "uchar",  "short",   "ushort",  "int",     "uint",
                                      "float", "double", "int8",    "uint8",   "int16",   "uint16",
                                      "int32", "uint32", "float32", "float64"};
  return std::any_of(std::begin(types), std::end(types), [&](const char* k) { return t == k; });
}
bool ply_integer_type(std::string_view t) { return ply_type(t) && t != "float" && t != "double" && t != "float32" && t != "float64"; }

PlyHeader parse_ply_header(const std::string& path, const std::string& data) {
  if (data.compare(0, 3, "ply") != 0 || data.size() < 4 || (data[3] != '\n' && data[3] != '\r'))
    fail(path, "does not start with the 'ply' magic line");
  // The first 'end_header' that is a whole line: OpenMesh's reader looks for exactly
  // that line and spins for ever on a file that has only, say, 'end_header_header'.
  size_t end = data.find("end_header");
  auto whole_line = [&](size_t at) {
    const size_t after = at + 10;
    return data[at - 1] == '\n' && (after == data.size() || data[after] == '\n' || data[after] == '\r');
  };
  while (end != std::string::npos && end <= (1u << 20) && !whole_line(end)) end = data.find("end_header", end + 1);
  if (end == std::string::npos || end > (1u << 20)) fail(path, "PLY header has no 'end_header' line");
  PlyHeader h;
  h.body = data.find('\n', end);
  h.body = h.body == std::string::npos ? data.size() : h.body + 1;
  std::istringstream hdr(data.substr(0, end));
  std::string line;
  uint64_t elements = 0;
  auto bad = [&](const char* what) { fail(path, std::string(what) + " '" + line.substr(0, 60) + "'"); };
  while (std::getline(hdr, line)) {
    auto tok = split_ws(line);
    if (tok.empty()) continue;
    if (tok[0] == "format") {
      double version = 0;
      // The only PLY version is 1.0; OpenMesh hangs on a version it cannot read.
      if (tok.size() != 3 || (tok[1] != "ascii" && tok[1] != "binary_little_endian" && tok[1] != "binary_big_endian") ||
          std::from_chars(tok[2].data(), tok[2].data() + tok[2].size(), version).ptr != tok[2].data() + tok[2].size() ||
          version != 1.0)
        bad("unknown PLY format line");
      if (!h.format.empty()) bad("a second PLY format line");
      h.format = std::string(tok[1]);
    } else if (tok[0] == "element") {
      uint64_t n = 0;
      if (tok.size() != 3 || !parse_u64(tok[2], n)) bad("bad PLY element line");
      elements += n;
      if (elements > data.size())
        fail(path, "wrong counts: PLY header declares more elements than its " + std::to_string(data.size()) +
                       " bytes can hold");
      h.elements.push_back({std::string(tok[1]), n, {}});
    } else if (tok[0] == "property") {
      if (h.elements.empty()) bad("a PLY property before any element");
      PlyProperty pr;
      if (tok.size() == 5 && tok[1] == "list" && ply_integer_type(tok[2]) && ply_type(tok[3]))
        pr = {true, std::string(tok[3]), std::string(tok[2]), std::string(tok[4])};
      else if (tok.size() == 3 && ply_type(tok[1]))
        pr = {false, std::string(tok[1]), "", std::string(tok[2])};
      else
        bad("bad PLY property line");
      h.elements.back().props.push_back(pr);
    } else if (tok[0] != "ply" && tok[0] != "comment" && tok[0] != "obj_info") {
      bad("bad PLY header line");
    }
  }
  if (h.format.empty()) fail(path, "PLY header has no format line");
  return h;
}

// The ASCII body, element by element as the header lists them. Values of the vertex
// element's x, y, z are read as their declared type and then rounded to float, as
// OpenMesh does; faces are fanned in file order like every other format.
std::vector<Triangle> read_ply_ascii(const std::string& path, const std::string& data, const PlyHeader& h) {
  std::string_view body = std::string_view(data).substr(h.body);
  size_t pos = 0;
  const PlyElement* cur = nullptr;  // where we are, for messages only
  uint64_t item = 0;
  auto where = [&] { return "element '" + cur->name + "' item " + std::to_string(item); };
  auto next = [&](std::string_view& tok) {
    while (pos < body.size() && std::isspace(static_cast<unsigned char>(body[pos]))) ++pos;
    const size_t b = pos;
    while (pos < body.size() && !std::isspace(static_cast<unsigned char>(body[pos]))) ++pos;
    if (pos == b) fail(path, "is truncated: the PLY body ends inside " + where());
    tok = body.substr(b, pos - b);
  };
  auto number = [&](std::string_view tok, const std::string& type) -> double {
    double d = 0;
    float f = 0;
    if (type == "float" || type == "float32") {
      if (parse_float(tok, f)) return double(f);
    } else if (type == "double" || type == "float64") {
      if (parse_double(tok, d)) return d;
    } else {
      int64_t i = 0;
      std::string_view t = !tok.empty() && tok.front() == '+' ? tok.substr(1) : tok;
      auto r = std::from_chars(t.data(), t.data() + t.size(), i);
      if (r.ec == std::errc() && r.ptr == t.data() + t.size()) return double(i);
    }
    fail(path, "bad PLY value '" + std::string(tok.substr(0, 40)) + "' (" + type + ") in " + where());
  };

  std::vector<Vec3> pts;
  std::vector<uint32_t> indices, poly_start;
  bool faces_seen = false;
  for (const PlyElement& el : h.elements) {
    const bool is_vertex = el.name == "vertex", is_face = el.name == "face";
    int xyz[3] = {-1, -1, -1};
    int face_list = -1;
    for (int k = 0; k < int(el.props.size()); ++k) {
      const PlyProperty& pr = el.props[k];
      if (is_vertex && !pr.list && pr.name.size() == 1 && pr.name[0] >= 'x' && pr.name[0] <= 'z') xyz[pr.name[0] - 'x'] = k;
      if (is_face && pr.list && (pr.name == "vertex_indices" || pr.name == "vertex_index")) face_list = k;
    }
    if (is_vertex && (xyz[0] < 0 || xyz[1] < 0 || xyz[2] < 0)) fail(path, "PLY vertex element has no x, y, z properties");
    if (is_vertex) pts.reserve(el.count);
    faces_seen |= is_face && face_list >= 0;
    std::string_view tok;
    cur = &el;
    for (item = 0; item < el.count; ++item) {
      float p[3] = {0, 0, 0};
      for (int k = 0; k < int(el.props.size()); ++k) {
        const PlyProperty& pr = el.props[k];
        if (!pr.list) {
          next(tok);
          const double v = number(tok, pr.type);
          for (int a = 0; a < 3; ++a)
            if (k == xyz[a]) p[a] = float(v);
          continue;
        }
        next(tok);
        const double c = number(tok, pr.count_type);
        if (!(c >= 0) || c > double(body.size() - pos))
          fail(path, "bad PLY list length '" + std::string(tok.substr(0, 40)) + "' in " + where());
        const uint64_t n = uint64_t(c);
        if (k == face_list && n >= 3) poly_start.push_back(uint32_t(indices.size()));
        for (uint64_t j = 0; j < n; ++j) {
          next(tok);
          const double v = number(tok, pr.type);
          if (k != face_list || n < 3) continue;  // fewer than 3: not a polygon (as OpenMesh)
          if (!(v >= 0) || v >= 4294967295.0)
            fail(path, "a face refers to vertex " + std::string(tok.substr(0, 20)) + ", which does not exist");
          indices.push_back(uint32_t(v));
        }
      }
      if (is_vertex) pts.push_back({p[0], p[1], p[2]});
    }
  }
  while (pos < body.size() && std::isspace(static_cast<unsigned char>(body[pos]))) ++pos;
  if (pos < body.size())
    fail(path, "wrong counts: the PLY body goes on after the elements its header declares");
  std::vector<Triangle> out;
  if (!faces_seen) return out;
  if (std::string err = fan_polygons(pts, indices, poly_start, out); !err.empty()) fail(path, err);
  return out;
}

}  // namespace

Scene read_ply(const std::string& path, const std::string& data) {
  const PlyHeader h = parse_ply_header(path, data);
  Scene s;
  s.triangles = h.format == "ascii" ? read_ply_ascii(path, data, h) : read_with_openmesh(path, data.size()).triangles;
  return s;
}

}  // namespace bvhlab::mesh_detail
