// Exact verification of closest hits (issue 6): for sampled rays, the closest hit is
// decided with CGAL's Exact_predicates_exact_constructions_kernel (Epeck) and compared
// with what the watertight float traversal (traversal/traverse.hpp, Woop, Benthin,
// Wald 2013) returned. The float answer can be wrong only through rounding, so this is
// the judge of last resort that the brute-force reference (same float test) cannot be.
//
// How a float ray is taken exactly: every float is a dyadic rational, and converting
// it to double and then to an Epeck point loses nothing, so org, dir, tmin, tmax and
// the triangle vertices are taken as the exact rationals their bits denote. The exact
// ray is { org + t*dir : tmin <= t <= tmax } (tmax = inf: unbounded).
//
// Exact hit of one triangle: CGAL::do_intersect / CGAL::intersection of the Ray_3
// from org + tmin*dir along dir with the Triangle_3, then the exact point's t along
// the ray, kept when t <= tmax. Two conventions, both those of the watertight test
// (whose determinant is exactly 0 in both cases, so it reports a miss) and of Embree:
//  - a zero-area triangle (collinear vertices) is never hit;
//  - a ray lying in the triangle's plane does not hit it (CGAL would answer a
//    segment there; the hit has measure zero and no meaningful t).
// The hit point's t is computed exactly (the plane equation, an Epeck construction);
// all hits lie on one ray from org, so the smallest t is the smallest exact squared
// distance |p - org|^2, and every triangle at exactly that t is recorded as a tie.
//
// Agreement of one ray:
//  - closest-hit sets: both miss; or ours names a triangle that the exact test hits at
//    exactly the closest exact distance (the exact closest triangle itself, or one
//    tied with it; when two triangles are at exactly the same distance either is
//    right). Our float t is not compared: it is a rounding of the exact t by design.
//  - any-hit sets: both miss; or ours names a triangle the exact test hits in
//    [tmin, tmax] (any one is a right answer).
//
// Candidates: only triangles whose box the exact ray can touch are tested exactly.
// The boxes come from the tree under test (its boxes contain its triangles exactly:
// invariant 1 and 2 of docs/tree-format.md, checked by check_tree) or, with no tree, from
// every included triangle (brute force). The box test is our own, in double, widened
// far beyond its rounding error, so it never drops a box the exact ray touches, and
// nodes are pruned only when their conservative entry is strictly beyond the exact
// closest hit so far (a tie is never pruned). Which triangle wins is decided exactly.
//
// Sampling: of a set of n rays, k = min(sample, n) are checked, the rays with index
// floor(i * n / k) for i = 0..k-1: evenly spread over the set (over the image, for
// primary rays), the same for every tree, no random choice involved.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "core/scene.hpp"
#include "core/tree.hpp"
#include "traversal/intersect.hpp"
#include "traversal/traverse.hpp"

namespace bvhlab {

// Per ray set in `eval` and experiments: small, so that eval stays fast.
inline constexpr uint32_t kDefaultExactSample = 256;

// The sampled ray indices of a set of `count` rays (see above), ascending.
std::vector<uint64_t> exact_sample_indices(uint64_t count, uint32_t sample);

struct ExactClosest {
  uint32_t tri = kNoHit;       // smallest index among the triangles at the closest exact distance
  std::vector<uint32_t> tied;  // every triangle at exactly that distance, ascending (tri included)
  uint64_t exact_tests = 0;    // triangles tested exactly
  bool at_tmin = false;        // the closest hit is exactly at t = tmin: the ray starts on the triangle
  bool hit() const { return tri != kNoHit; }
};

// Whether the exact ray hits triangle `tri` of `scene` (conventions above).
bool exact_hits(const Scene& scene, uint32_t tri, const Ray& ray);

// The exact closest hit in [tmin, tmax]. `filter`: the tree whose boxes select the
// candidates, or nullptr for every included triangle.
ExactClosest exact_closest_hit(const Scene& scene, const Tree* filter, const Ray& ray);

struct ExactDisagreement {
  uint64_t ray = 0;  // index into the ray set
  Hit ours;
  uint32_t exact = kNoHit;  // the exact closest triangle (kNoHit: miss)
  // The exact hit is at t = tmin exactly (an origin on the surface, as random rays in
  // a flat scene's box have): the float t of such a hit is a rounding of 0 whose sign
  // decides hit or miss, so no float test can promise it (Woop et al. 2013 make the
  // edge tests watertight, not t).
  bool starts_on_surface = false;
};

struct ExactAgreement {
  uint64_t rays = 0;      // rays checked
  uint64_t agreeing = 0;
  double fraction = 1.0;  // agreeing / rays; 1 for no rays
  uint64_t ties = 0;      // checked rays whose exact closest distance is shared by several triangles
  uint64_t starts_on_surface = 0;  // disagreements with starts_on_surface set
  std::vector<uint64_t> sampled;                 // the checked ray indices
  std::vector<ExactDisagreement> disagreements;  // every one, in ray order
};

// Checks `ours` (ours[k] answers rays[indices[k]]) against the exact answer. On the
// calling thread: sample sizes are small, and it keeps CGAL's lazy kernel (whose
// thread safety depends on how CGAL was configured) out of any thread pool.
ExactAgreement agree_with_exact(const Scene& scene, const Tree* filter, std::span<const Ray> rays,
                                std::span<const uint64_t> indices, std::span<const Hit> ours, Query q);

// The exact closest hits of rays[indices[k]], candidates filtered by `filter` (nullptr:
// brute force). They depend on the scene and the rays alone, so checking several trees'
// answers against them pays for the exact search once (tests/test_robustness.cpp).
std::vector<ExactClosest> exact_closest_hits(const Scene& scene, const Tree* filter, std::span<const Ray> rays,
                                             std::span<const uint64_t> indices);
// agree_with_exact's closest-hit check with the exact answers already known:
// exact[k] answers the ray that ours[k] answers, rays[indices[k]].
ExactAgreement agree_with_exact(std::span<const ExactClosest> exact, std::span<const uint64_t> indices,
                                std::span<const Hit> ours);
// The whole check for one ray set: samples `sample` rays, traces them through `tree`
// with the watertight traversal (the timing kernel, closest or any hit as `q`), and
// compares with the exact answer, candidates filtered by `tree`.
ExactAgreement verify_exact(const Scene& scene, const Tree& tree, std::span<const Ray> rays, Query q,
                            uint32_t sample);

}  // namespace bvhlab
