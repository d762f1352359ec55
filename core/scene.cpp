#include "core/scene.hpp"

#include <algorithm>
#include <cstdio>
#include <cstring>

namespace bvhlab {

void Scene::classify() {
  excluded.clear();
  for (uint32_t i = 0; i < triangle_count(); ++i)
    if (!triangles[i].is_finite()) excluded.push_back(i);
}

bool Scene::is_excluded(uint32_t i) const {
  return std::binary_search(excluded.begin(), excluded.end(), i);
}

Aabb Scene::bounds() const {
  Aabb b;
  size_t e = 0;
  for (uint32_t i = 0; i < triangle_count(); ++i) {
    if (e < excluded.size() && excluded[e] == i) { ++e; continue; }
    b.extend(triangles[i].bounds());
  }
  return b;
}

uint64_t scene_hash(const Scene& scene) {
  static_assert(sizeof(float) == 4);
  uint64_t h = 0xcbf29ce484222325ull;
  auto feed = [&h](float f) {
    uint32_t bits;
    std::memcpy(&bits, &f, 4);
    for (int k = 0; k < 4; ++k) {  // little-endian byte order, independent of the host
      h ^= (bits >> (8 * k)) & 0xffu;
      h *= 0x100000001b3ull;
    }
  };
  for (const Triangle& t : scene.triangles)
    for (const Vec3& v : {t.v0, t.v1, t.v2}) { feed(v.x); feed(v.y); feed(v.z); }
  return h;
}

uint64_t fnv1a64(const std::string& bytes) {
  uint64_t h = 0xcbf29ce484222325ull;
  for (unsigned char c : bytes) {
    h ^= c;
    h *= 0x100000001b3ull;
  }
  return h;
}

std::string hash_hex(uint64_t h) {
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h));
  return buf;
}

BuildInput make_build_input(const Scene& scene) {
  BuildInput in;
  in.triangle_count = scene.triangle_count();
  in.scene = &scene;
  const uint32_t n = scene.included_count();
  in.bounds.reserve(n);
  in.centroids.reserve(n);
  in.ids.reserve(n);
  size_t e = 0;
  for (uint32_t i = 0; i < scene.triangle_count(); ++i) {
    if (e < scene.excluded.size() && scene.excluded[e] == i) { ++e; continue; }
    const Aabb b = scene.triangles[i].bounds();
    in.bounds.push_back(b);
    in.centroids.push_back(b.center());
    in.ids.push_back(i);
  }
  return in;
}

}  // namespace bvhlab
