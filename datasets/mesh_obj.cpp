// OBJ (Wavefront's geometry format, as its "Object Files (.obj)" specification
// describes it), read here as a triangle soup: `v` and `f` statements only, every
// group and object merged in file order, each polygon fanned (v0, vi, vi+1) with
// its degenerate triangles kept, so triangle i is the i-th fan triangle of the file.
//
// OpenMesh's OBJ reader, used before, loses input docs/scenes.md needs: it drops a face's
// repeated corners before fanning (a 66-corner polygon that repeats one vertex gave
// 63 triangles, `f 1 1 2` none), skips without a word a `v` line whose coordinates
// its stream extraction cannot read (nan, inf, 1e40), which shifts every later
// index, reads `f 1 2 3.5` as `f 1 2 3` and `f 1 2 3 extra` as a triangle, does
// not join `\` continuation lines, and asserts on an empty vertex field.
//
// Rules:
//  - `v x y z` takes optional trailing numbers, which are checked and ignored: w
//    (the spec's weight for rational curves, meaningless for polygons) or a colour
//    `r g b [a]` as several exporters write it. Coordinates go through from_chars
//    (mesh_detail::parse_float): nan and inf are kept as such and a value beyond
//    float's range becomes an infinity, so the triangles that use them are excluded
//    by Scene::classify(), never dropped; a value too small for float becomes 0.
//  - `f` corners are `v`, `v/t`, `v//n` or `v/t/n` with integer indices; only v is
//    used. A positive index counts from 1 and may refer to a vertex defined later in
//    the file (it is resolved at the end); a negative one counts back from the last
//    vertex defined so far (-1 is that vertex).
//  - Every other statement (vt, vn, vp, g, o, s, usemtl, mtllib, l, p, curves and
//    surfaces) is ignored; `#` starts a comment; a line that ends in `\` (blanks
//    aside, and not in a comment) continues on the next line. CRLF ends and tabs are
//    blanks.
//  - Errors name the file and the 1-based line of the statement, and use OBJ's own
//    1-based vertex numbers.
#include <charconv>
#include <cstdint>
#include <limits>
#include <string>
#include <string_view>
#include <system_error>

#include "datasets/mesh_detail.hpp"

namespace bvhlab::mesh_detail {
namespace {

bool is_blank(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f'; }

// The next whitespace-separated token of `rest`, removed from it; empty at the end.
std::string_view next_token(std::string_view& rest) {
  size_t b = 0;
  while (b < rest.size() && is_blank(rest[b])) ++b;
  size_t e = b;
  while (e < rest.size() && !is_blank(rest[e])) ++e;
  const std::string_view tok = rest.substr(b, e - b);
  rest.remove_prefix(e);
  return tok;
}

// Statements of the file: comments removed, `\` continuation lines joined (the
// backslash becomes a space, so `f 1 2\` + `3` is `f 1 2 3`), each with the line it
// starts on. Lines are views into the file; only joined statements are copied.
class StatementReader {
 public:
  explicit StatementReader(std::string_view data) : data_(data) {
    // A UTF-8 byte order mark would otherwise turn the first keyword into an unknown
    // one and drop that statement silently.
    if (data_.substr(0, 3) == "\xEF\xBB\xBF") data_.remove_prefix(3);
  }

  bool next(std::string_view& statement, size_t& line) {
    if (pos_ >= data_.size()) return false;
    line = line_ + 1;
    bool more = false;
    std::string_view l = take_line(more);
    if (!more) {
      statement = l;
      return true;
    }
    joined_.assign(l);
    while (more && pos_ < data_.size()) {
      joined_ += ' ';
      joined_ += take_line(more);
    }
    statement = joined_;
    return true;
  }

 private:
  // One physical line without its end, comment or trailing blanks; `more` when it
  // ends in a continuation backslash (removed). A `\` inside a comment continues
  // nothing: a comment such as `# C:\models\` must not swallow the next statement.
  std::string_view take_line(bool& more) {
    size_t end = data_.find('\n', pos_);
    if (end == std::string_view::npos) end = data_.size();
    std::string_view l = data_.substr(pos_, end - pos_);
    pos_ = end + 1;
    ++line_;
    const size_t hash = l.find('#');
    const bool comment = hash != std::string_view::npos;
    if (comment) l = l.substr(0, hash);
    while (!l.empty() && is_blank(l.back())) l.remove_suffix(1);
    more = !comment && !l.empty() && l.back() == '\\';
    if (more) l.remove_suffix(1);
    return l;
  }

  std::string_view data_;
  size_t pos_ = 0;
  size_t line_ = 0;  // physical lines taken so far
  std::string joined_;
};

// A face index as written: an optional '-' and digits, the whole token. Out of
// int64's range is reported as such, so the message can quote the token.
enum class IndexParse { kOk, kMalformed, kHuge };
IndexParse parse_index(std::string_view tok, int64_t& out) {
  if (tok.empty()) return IndexParse::kMalformed;
  const auto [p, ec] = std::from_chars(tok.data(), tok.data() + tok.size(), out);
  if (p != tok.data() + tok.size() || (ec != std::errc() && ec != std::errc::result_out_of_range))
    return IndexParse::kMalformed;
  return ec == std::errc() ? IndexParse::kOk : IndexParse::kHuge;
}

// A later vertex a face referred to, checked once the whole file is read.
struct ForwardReference {
  size_t line;
  int64_t number;  // OBJ's 1-based vertex number
};

}  // namespace

Scene read_obj(const std::string& path, const std::string& data) {
  if (has_nul(data)) fail(path, "contains binary data, not a text OBJ");
  std::vector<Vec3> pts;
  std::vector<uint32_t> indices, poly_start;
  std::vector<ForwardReference> forward;
  StatementReader reader(data);
  std::string_view statement;
  size_t line = 0;
  auto at = [&] { return "line " + std::to_string(line) + ": "; };
  auto quote = [](std::string_view tok) { return "'" + std::string(tok.substr(0, 30)) + "'"; };

  while (reader.next(statement, line)) {
    std::string_view rest = statement;
    const std::string_view keyword = next_token(rest);
    if (keyword == "v") {
      float c[3] = {0, 0, 0};
      size_t n = 0;
      for (std::string_view tok = next_token(rest); !tok.empty(); tok = next_token(rest), ++n) {
        float f = 0;
        if (!parse_float(tok, f)) fail(path, at() + quote(tok) + " is not a number");
        if (n < 3) c[n] = f;
      }
      if (n != 3 && n != 4 && n != 6 && n != 7)
        fail(path, at() + "a 'v' line holds x y z, then optionally w or a colour r g b [a]; this one has " +
                       std::to_string(n) + " numbers");
      if (pts.size() == std::numeric_limits<uint32_t>::max()) fail(path, "has more than 2^32 - 1 vertices");
      pts.push_back({c[0], c[1], c[2]});
    } else if (keyword == "f") {
      const size_t first = indices.size();
      for (std::string_view tok = next_token(rest); !tok.empty(); tok = next_token(rest)) {
        // Split the corner at its slashes: v, v/t, v//n or v/t/n.
        const size_t s1 = tok.find('/');
        const std::string_view v = tok.substr(0, s1);
        bool ok = true;
        if (s1 != std::string_view::npos) {
          const std::string_view tail = tok.substr(s1 + 1);
          const size_t s2 = tail.find('/');
          const std::string_view t = tail.substr(0, s2);
          int64_t ignored = 0;
          if (s2 == std::string_view::npos) {
            ok = parse_index(t, ignored) != IndexParse::kMalformed;  // v/t
          } else {
            const std::string_view nrm = tail.substr(s2 + 1);
            ok = (t.empty() || parse_index(t, ignored) != IndexParse::kMalformed) &&  // v//n or v/t/n
                 parse_index(nrm, ignored) != IndexParse::kMalformed;
          }
        }
        int64_t number = 0;
        const IndexParse parsed = ok ? parse_index(v, number) : IndexParse::kMalformed;
        if (parsed == IndexParse::kMalformed)
          fail(path, at() + "face corner " + quote(tok) +
                         " is malformed (expected an integer vertex index as v, v/t, v//n or v/t/n)");
        if (parsed == IndexParse::kOk && number == 0)  // -0 too
          fail(path, at() + "face refers to vertex " + std::string(v) + ", but OBJ numbers vertices from 1");
        const size_t defined = pts.size();
        const bool relative = v.front() == '-';
        if (parsed == IndexParse::kHuge || (relative && uint64_t(-(number + 1)) >= defined))
          fail(path, at() + "face refers to vertex " + std::string(v.substr(0, 30)) + " but only " +
                         std::to_string(defined) + " are defined" + (relative ? " before it" : ""));
        if (number > 0 && uint64_t(number) > defined) forward.push_back({line, number});
        // A forward reference beyond 2^32 can never resolve (the vertex count is
        // capped there); its placeholder is never used, the check below fails first.
        const int64_t index = number > 0 ? number - 1 : int64_t(defined) + number;
        indices.push_back(index <= int64_t(std::numeric_limits<uint32_t>::max()) ? uint32_t(index) : 0);
      }
      const size_t corners = indices.size() - first;
      if (corners < 3)
        fail(path, at() + "face has " + std::to_string(corners) + " vertices, a polygon needs at least 3");
      poly_start.push_back(uint32_t(first));
      if (indices.size() > std::numeric_limits<uint32_t>::max())
        fail(path, "has more than 2^32 - 1 face corners");
    }
    // Every other statement is ignored (see the top of the file).
  }

  for (const ForwardReference& r : forward)
    if (uint64_t(r.number) > pts.size())
      fail(path, "line " + std::to_string(r.line) + ": face refers to vertex " + std::to_string(r.number) +
                     " but only " + std::to_string(pts.size()) + " are defined");
  Scene s;
  if (std::string err = fan_polygons(pts, indices, poly_start, s.triangles); !err.empty()) fail(path, err);
  return s;
}

}  // namespace bvhlab::mesh_detail
