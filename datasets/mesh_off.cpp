// OFF (Geomview's Object File Format): text OFF is parsed here, binary OFF is
// checked here and read by OpenMesh. On a `nan`/`inf` coordinate OpenMesh's text
// reader fails its stream extraction and the file loads as zero faces while
// read_mesh still returns true, so text OFF never goes to it.
#include <algorithm>
#include <cctype>
#include <string_view>

#include "datasets/mesh_detail.hpp"

namespace bvhlab::mesh_detail {
namespace {

// Text OFF ([ST][C][N][4]OFF): line based, '#' starts a comment; extra fields on a
// vertex line (normals, colours, texture coordinates) and on a face line (colour)
// are ignored.

class LineReader {
 public:
  explicit LineReader(std::string_view data) : data_(data) {}
  // Next line with content, comments stripped; false at the end.
  bool next(std::string_view& line) {
    while (pos_ < data_.size()) {
      size_t end = data_.find('\n', pos_);
      if (end == std::string_view::npos) end = data_.size();
      std::string_view l = data_.substr(pos_, end - pos_);
      pos_ = end + 1;
      ++line_no_;
      if (size_t hash = l.find('#'); hash != std::string_view::npos) l = l.substr(0, hash);
      bool blank = std::all_of(l.begin(), l.end(), [](char c) { return std::isspace(static_cast<unsigned char>(c)); });
      if (!blank) { line = l; return true; }
    }
    return false;
  }
  size_t line_no() const { return line_no_; }
  size_t offset() const { return std::min(pos_, data_.size()); }

 private:
  std::string_view data_;
  size_t pos_ = 0;
  size_t line_no_ = 0;
};

struct OffHeader {
  bool binary = false;
  bool homogeneous = false;  // 4OFF: x y z w
  uint64_t vertices = 0, faces = 0;
  size_t body_offset = 0;    // first byte after the header (binary OFF)
};

OffHeader read_off_header(const std::string& path, std::string_view data, LineReader& lines) {
  OffHeader h;
  std::string_view line;
  if (!lines.next(line)) fail(path, "has no OFF header");
  auto tok = split_ws(line);
  std::string kw(tok[0]);
  if (kw.size() < 3 || kw.compare(kw.size() - 3, 3, "OFF") != 0)
    fail(path, "does not start with an OFF keyword (found '" + kw.substr(0, 20) + "')");
  for (size_t i = 0; i + 3 < kw.size(); ++i) {
    char c = kw[i];
    if (c == '4') h.homogeneous = true;
    else if (c == 'n') fail(path, "nOFF (arbitrary dimension) is not supported");
    else if (c != 'S' && c != 'T' && c != 'C' && c != 'N')
      fail(path, "unknown OFF keyword '" + kw.substr(0, 20) + "'");
  }
  size_t t = 1;
  if (tok.size() > 1 && lower(tok[1]) == "binary") {
    h.binary = true;
    h.body_offset = lines.offset();
    return h;
  }
  if (tok.size() <= t) {
    if (!lines.next(line)) fail(path, "is truncated: no vertex/face counts after the OFF keyword");
    tok = split_ws(line);
    t = 0;
  }
  if (tok.size() < t + 2 || !parse_u64(tok[t], h.vertices) || !parse_u64(tok[t + 1], h.faces))
    fail(path, "line " + std::to_string(lines.line_no()) + ": expected 'vertices faces [edges]' counts");
  // Each vertex line takes at least 6 bytes ("0 0 0\n"), each face line 8: counts a
  // file cannot hold are rejected before anything is allocated for them.
  if (h.vertices > data.size() / 6 || h.faces > data.size() / 8 ||
      6 * h.vertices + 8 * h.faces > data.size())
    fail(path, "wrong counts: header declares " + std::to_string(h.vertices) + " vertices and " +
                   std::to_string(h.faces) + " faces, more than its " + std::to_string(data.size()) +
                   " bytes can hold");
  return h;
}

Scene parse_text_off(const std::string& path, LineReader& lines, const OffHeader& h) {
  const size_t coords = h.homogeneous ? 4 : 3;
  std::vector<Vec3> pts;
  pts.reserve(h.vertices);
  std::string_view line;
  for (uint64_t v = 0; v < h.vertices; ++v) {
    if (!lines.next(line))
      fail(path, "is truncated: header declares " + std::to_string(h.vertices) + " vertices, file ends after " +
                     std::to_string(v));
    auto tok = split_ws(line);
    float c[4] = {0, 0, 0, 1};
    if (tok.size() < coords)
      fail(path, "line " + std::to_string(lines.line_no()) + ": vertex " + std::to_string(v) + " has " +
                     std::to_string(tok.size()) + " coordinates, expected " + std::to_string(coords));
    for (size_t k = 0; k < coords; ++k)
      if (!parse_float(tok[k], c[k]))
        fail(path, "line " + std::to_string(lines.line_no()) + ": '" + std::string(tok[k].substr(0, 30)) +
                       "' is not a number");
    if (h.homogeneous) pts.push_back({c[0] / c[3], c[1] / c[3], c[2] / c[3]});
    else pts.push_back({c[0], c[1], c[2]});
  }
  Scene s;
  s.triangles.reserve(h.faces);  // exact for triangle meshes, the common case
  std::vector<uint32_t> idx;
  for (uint64_t f = 0; f < h.faces; ++f) {
    if (!lines.next(line))
      fail(path, "is truncated: header declares " + std::to_string(h.faces) + " faces, file ends after " +
                     std::to_string(f));
    auto tok = split_ws(line);
    uint64_t n = 0;
    auto where = [&] { return "line " + std::to_string(lines.line_no()) + ": face " + std::to_string(f); };
    if (!parse_u64(tok[0], n)) fail(path, where() + " does not start with a vertex count");
    if (n < 3) fail(path, where() + " has " + std::to_string(n) + " vertices, a polygon needs at least 3");
    if (tok.size() < n + 1)
      fail(path, where() + " lists " + std::to_string(tok.size() - 1) + " of its " + std::to_string(n) + " vertices");
    idx.resize(n);
    for (uint64_t k = 0; k < n; ++k) {
      uint64_t i = 0;
      if (!parse_u64(tok[k + 1], i) || i >= pts.size())
        fail(path, where() + ": vertex index '" + std::string(tok[k + 1].substr(0, 30)) + "' is not in 0.." +
                       std::to_string(pts.size() == 0 ? 0 : pts.size() - 1));
      idx[k] = static_cast<uint32_t>(i);
    }
    fan(pts, idx.data(), n, s.triangles);
  }
  if (lines.next(line))
    fail(path, "wrong counts: line " + std::to_string(lines.line_no()) + " holds more data after the " +
                   std::to_string(h.faces) + " faces the header declares");
  return s;
}

// Binary OFF: 32-bit big-endian counts and records after "OFF BINARY".
Scene read_binary_off(const std::string& path, std::string_view data, const OffHeader& h) {
  auto be32 = [&](size_t off) {
    const auto* b = reinterpret_cast<const unsigned char*>(data.data() + off);
    return (uint32_t(b[0]) << 24) | (uint32_t(b[1]) << 16) | (uint32_t(b[2]) << 8) | b[3];
  };
  size_t off = h.body_offset;
  if (data.size() < off + 12) fail(path, "is truncated: binary OFF without its counts");
  uint64_t nv = be32(off), nf = be32(off + 4);
  const uint64_t body = data.size() - off - 12;
  // A vertex is 12 bytes, a face at least 16 (count, three indices).
  if (nv > body / 12 || nf > body / 16 || 12 * nv + 16 * nf > body)
    fail(path, "wrong counts: binary OFF header declares " + std::to_string(nv) + " vertices and " +
                   std::to_string(nf) + " faces, more than its " + std::to_string(data.size()) + " bytes can hold");
  ReadResult r = read_with_openmesh(path, data.size(), /*binary=*/true);
  if (r.faces != nf)
    fail(path, "wrong counts: binary OFF header declares " + std::to_string(nf) + " faces, OpenMesh read " +
                   std::to_string(r.faces));
  Scene s;
  s.triangles = std::move(r.triangles);
  return s;
}

}  // namespace

Scene read_off(const std::string& path, const std::string& data) {
  LineReader lines(data);
  OffHeader h = read_off_header(path, data, lines);
  if (h.binary) return read_binary_off(path, data, h);
  if (has_nul(data)) fail(path, "contains binary data but its header does not say OFF BINARY");
  return parse_text_off(path, lines, h);
}

}  // namespace bvhlab::mesh_detail
