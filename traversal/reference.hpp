// Independent answers to check a traversal against (DESIGN.md: "a naive reference
// beside every accelerated query", the CGAL habit):
//  - brute force: every included triangle, with the same watertight test
//    (traversal/intersect.hpp) and the same (t, index) tie-break, so a correct tree
//    agrees with it on every ray, bit for bit; O(rays * triangles), for small scenes;
//  - Embree's native scene (traversal/embree_scene.hpp), for every size. Its robust
//    triangle test is not ours, so rays through shared edges may name the neighbour
//    triangle: those show up as disagreements, listed, never hidden.
//
// Agreement of one ray: closest-hit sets need the same triangle and t within
// kAgreeRelT relative (|a - b| <= kAgreeRelT * max(|a|, |b|)); two misses agree.
// Any-hit sets compare hit/miss only.
//
// Ties (Embree only): on coincident or overlapping triangles (CAD exports, scanned
// meshes) two triangles are hit at the same t, and Embree may name the other one. A
// closest-hit disagreement is judged again with our own watertight test on Embree's
// triangle: if it hits there at our t (same tolerance) and is not closer by our hit
// rule (smaller t, then smaller index), the two answers are equally right. It is
// counted as a tie and as agreement; everything else stays a disagreement, listed.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "core/executor.hpp"
#include "core/scene.hpp"
#include "traversal/intersect.hpp"
#include "traversal/traverse.hpp"

namespace bvhlab {

class EmbreeScene;

inline constexpr uint32_t kBruteForceMaxTriangles = 20000;
inline constexpr double kAgreeRelT = 1e-5;

Hit brute_force_one(const Scene& scene, const Ray& ray, Query q);
// Parallel over rays in `exec`; every included triangle per ray.
std::vector<Hit> brute_force(const Scene& scene, std::span<const Ray> rays, Query q, Executor& exec);

struct Disagreement {
  uint64_t ray = 0;  // index into the ray set
  Hit ours;
  Hit reference;
};

struct Agreement {
  std::string reference_kind;  // "brute_force" or "embree"
  uint64_t rays = 0;
  uint64_t agreeing = 0;       // ties included
  uint64_t ties = 0;           // Embree named another triangle hit at our t (see above)
  double fraction = 1.0;       // agreeing / rays; 1 for an empty set
  std::vector<Disagreement> disagreements;  // every one, in ray order
};

bool hits_agree(const Hit& ours, const Hit& ref, Query q);
Agreement compare_hits(std::span<const Hit> ours, std::span<const Hit> ref, Query q, std::string reference_kind);
// True when `ref` names another triangle that our own test hits at `ours`'s t and that
// our hit rule does not prefer: a tie, not a wrong answer (closest hit only).
bool is_tie(const Scene& scene, const Ray& ray, const Hit& ours, const Hit& ref);

// Picks the reference: brute force when the scene has at most `brute_force_max`
// included triangles, else Embree (`embree` when given, else a MEDIUM scene built here).
Agreement agree_with_reference(const Scene& scene, std::span<const Ray> rays, Query q, std::span<const Hit> ours,
                               Executor& exec, const EmbreeScene* embree = nullptr,
                               uint32_t brute_force_max = kBruteForceMaxTriangles);

}  // namespace bvhlab
