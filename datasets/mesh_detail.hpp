// Internal pieces of the mesh file readers (datasets/mesh_*.cpp), one reader per
// format: the checks and number parsing they share, the fan that gives docs/scenes.md's
// triangle order, and OpenMesh's reads run in an isolated child process
// (datasets/mesh_openmesh.cpp). Not part of the scene API (datasets/scenes.hpp).
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <string_view>
#include <vector>

#include "core/scene.hpp"

namespace bvhlab::mesh_detail {

// Throws InputError("PATH: WHAT"): every message names the file first.
[[noreturn]] void fail(const std::string& path, const std::string& what);

// A NUL byte in the first 64 KiB: binary data where text was expected.
bool has_nul(std::string_view data);

// Locale-independent number parsing with std::from_chars that accepts what text mesh
// files contain: a leading '+', nan / inf / infinity in any case, and out-of-range
// values, which become an infinity (overflow) or a zero (underflow). False when `tok`
// is not one whole number. parse_float rounds out-of-range floats through double, so
// 1e40 is +inf and 1e-50 is 0, never an error.
bool parse_double(std::string_view tok, double& out);
bool parse_float(std::string_view tok, float& out);
// Digits only (no sign), the whole token.
bool parse_u64(std::string_view tok, uint64_t& out);

std::vector<std::string_view> split_ws(std::string_view line);
std::string lower(std::string_view s);

// Appends the fan (v0, v[i], v[i+1]) of one polygon, the triangle order of docs/scenes.md.
void fan(const std::vector<Vec3>& pts, const uint32_t* idx, size_t n, std::vector<Triangle>& out);
// Polygon p is indices[starts[p] .. starts[p + 1]) (the last runs to the end). Fans
// them all into `out`, or returns a message naming the first index out of range.
std::string fan_polygons(const std::vector<Vec3>& pts, const std::vector<uint32_t>& indices,
                         const std::vector<uint32_t>& starts, std::vector<Triangle>& out);

// What an OpenMesh read sends back from its child process.
struct ReadResult {
  std::vector<Triangle> triangles;
  uint64_t faces = 0;     // polygons the reader delivered
  uint64_t vertices = 0;
};
// Runs `read` in a forked child under a deadline that grows with the file size; an
// abort, a crash or a hang there is one InputError naming `path` here, and an
// InputError thrown by `read` comes back as itself. Serialised, since OpenMesh's
// readers keep global state.
ReadResult run_isolated(const std::string& path, size_t file_size, const std::function<ReadResult()>& read);
// OpenMesh's reader for `path` (chosen by its extension) into a soup that keeps every
// polygon in file order, with no halfedge connectivity; `binary` asks for the binary
// variant of formats that have both (OFF).
ReadResult read_with_openmesh(const std::string& path, size_t file_size, bool binary = false);

// One reader per format. `data` is the whole file, non-empty; the caller
// (load_mesh_file) checks the triangle count and classifies the scene.
Scene read_off(const std::string& path, const std::string& data);  // datasets/mesh_off.cpp
Scene read_obj(const std::string& path, const std::string& data);  // datasets/mesh_obj.cpp
Scene read_ply(const std::string& path, const std::string& data);  // datasets/mesh_ply.cpp
Scene read_stl(const std::string& path, const std::string& data);  // datasets/mesh_stl.cpp
Scene read_om(const std::string& path, const std::string& data);   // datasets/mesh_om.cpp

}  // namespace bvhlab::mesh_detail
