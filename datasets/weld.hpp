// Triangle soup -> connected OpenMesh TriMesh, shared by the modifiers that need
// halfedge connectivity (`@subdiv=K` Loop subdivision, `@lod=R` decimation), and the
// on-disk triangle cache their slow results go through.
//
// Welding is by exact vertex position (bit pattern, -0 == +0): a soup that came from
// an indexed mesh gets its connectivity back, and nothing that merely lies close is
// merged. A face OpenMesh refuses (complex edge, repeated vertex) is added with its own
// copies of its vertices, so it becomes a separate patch with a boundary and every
// input face is kept, in input order.
#pragma once

#include <OpenMesh/Core/Mesh/TriMesh_ArrayKernelT.hh>

#include <cstdint>
#include <filesystem>
#include <optional>
#include <vector>

#include "core/scene.hpp"

namespace bvhlab::detail {

// Float points are enough: the scene stores float32 anyway.
struct WeldTraits : OpenMesh::DefaultTraits {
  using Point = OpenMesh::Vec3f;
};
using WeldedMesh = OpenMesh::TriMesh_ArrayKernelT<WeldTraits>;

enum class NonFinite {
  SeparatePatch,  // added as an isolated face (subdivision keeps the 4^K count)
  Skip,           // left out; the caller deals with them
};

// Adds every triangle of `in` to the empty `mesh`, face i of the mesh being triangle i
// of `in` (minus skipped ones). Non-finite triangles never share vertices with finite
// ones, so a NaN cannot spread.
void weld_soup(const Scene& in, WeldedMesh& mesh, NonFinite non_finite);

// The mesh's faces as a scene (classify()ed), in face order.
Scene mesh_to_scene(const WeldedMesh& mesh, const std::string& name);

// A cache file of triangles: 8-byte magic, u32 format version, u32 parameter, u64
// hash of the input scene, u64 triangle count, then the triangles as float32 (docs/scenes.md
// hash order). Little-endian hosts only, like the tree format; anything unexpected
// is a miss. `count` nullopt accepts any count (results whose size is not known in
// advance).
struct TriCacheKey {
  char magic[8];
  uint32_t version = 0;
  uint32_t param = 0;
  uint64_t source_hash = 0;
};
bool read_tri_cache(const std::filesystem::path& file, const TriCacheKey& key, std::optional<uint64_t> count,
                    std::vector<Triangle>& out);
// Written to a private temporary name and renamed, so a reader never sees half a
// file and concurrent writers of the same key just replace one another. A cache that
// cannot be written (read-only home, full disk) is no error.
void write_tri_cache(const std::filesystem::path& file, const TriCacheKey& key, const std::vector<Triangle>& tris);

}  // namespace bvhlab::detail
