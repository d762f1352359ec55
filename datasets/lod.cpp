// `@lod=R` (docs/scenes.md): decimation by quadric error metrics (Garland & Heckbert
// 1997, "Surface simplification using quadric error metrics", SIGGRAPH '97) through
// OpenMesh::Decimater::DecimaterT + ModQuadricT, on a TriMesh welded from the soup
// exactly as `@subdiv` welds it (datasets/weld.hpp).
//
// Why these choices:
//  - The quadric module with no error bound is the priority only: the decimater runs
//    until the face count is reached, which is what "a fraction R" means.
//  - ModNormalFlippingT (binary, 90 degrees) refuses collapses that fold a face over;
//    a fold-over is a visible crack in the image-space error we report.
//  - Faces OpenMesh refused while welding are separate patches; their boundary
//    vertices may still collapse, so a soup decimates too, just less far.
#include "datasets/lod.hpp"

#include <OpenMesh/Tools/Decimater/DecimaterT.hh>
#include <OpenMesh/Tools/Decimater/ModNormalFlippingT.hh>
#include <OpenMesh/Tools/Decimater/ModQuadricT.hh>

#include <bit>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <sstream>

#include "core/error.hpp"
#include "datasets/scenes.hpp"
#include "datasets/weld.hpp"

namespace bvhlab::detail {
namespace {

constexpr TriCacheKey cache_key(uint64_t source_hash, float ratio) {
  TriCacheKey k{{'B', 'V', 'H', 'L', 'L', 'O', 'D', 'R'}};
  // Bump when the decimation changes (modules, their settings, target rounding): a
  // cache hit must give what decimate() gives now.
  k.version = 1;
  k.param = std::bit_cast<uint32_t>(ratio);
  k.source_hash = source_hash;
  return k;
}

// Below this many input triangles decimating takes milliseconds.
constexpr uint32_t kCacheMinTriangles = 1u << 14;

}  // namespace

Scene decimate(const Scene& in, double ratio) {
  if (!(ratio > 0.0 && ratio <= 1.0))
    throw InputError(in.name + ": @lod=" + std::to_string(ratio) + " is not valid (R must be in (0, 1])");
  if (ratio == 1.0 || in.triangles.empty()) return in;

  WeldedMesh mesh;
  weld_soup(in, mesh, NonFinite::Skip);
  const size_t finite = mesh.n_faces();
  // The ratio as float, as the cache keys it, so a cache hit and a fresh run agree.
  const double r = double(float(ratio));
  const size_t target = std::max<size_t>(1, size_t(std::llround(r * double(finite))));
  if (target < finite) {
    mesh.request_face_normals();  // ModNormalFlippingT compares them before and after
    mesh.update_face_normals();
    using Decimater = OpenMesh::Decimater::DecimaterT<WeldedMesh>;
    Decimater dec(mesh);
    OpenMesh::Decimater::ModQuadricT<WeldedMesh>::Handle quadric;
    OpenMesh::Decimater::ModNormalFlippingT<WeldedMesh>::Handle flipping;
    dec.add(quadric);
    dec.add(flipping);
    dec.module(quadric).unset_max_err();
    BVHLAB_CHECK(dec.initialize());
    dec.decimate_to_faces(0, target);
    mesh.garbage_collection();
  }
  Scene out = mesh_to_scene(mesh, in.name);
  for (uint32_t i : in.excluded) out.triangles.push_back(in.triangles[i]);
  out.classify();
  return out;
}

Scene cached_decimate(const Scene& in, double ratio) {
  if (ratio == 1.0 || in.triangle_count() < kCacheMinTriangles) return decimate(in, ratio);
  const uint64_t source_hash = scene_hash(in);
  const float rf = float(ratio);
  const TriCacheKey key = cache_key(source_hash, rf);
  std::ostringstream name;
  name << hash_hex(source_hash) << "-" << in.triangle_count() << "-r" << std::hex << key.param << ".tris";
  const auto file = std::filesystem::path(cache_dir()) / "lod" / name.str();
  Scene out;
  out.name = in.name;
  if (read_tri_cache(file, key, std::nullopt, out.triangles)) {
    out.classify();
    return out;
  }
  out = decimate(in, ratio);
  write_tri_cache(file, key, out.triangles);
  return out;
}

}  // namespace bvhlab::detail
