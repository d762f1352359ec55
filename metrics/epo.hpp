// EPO, "end-point overlap": Aila, Karras, Laine 2013, "On quality metrics of bounding
// volume hierarchies", HPG. SAH assumes rays end nowhere; real rays end on the scene
// surface, and a ray ending inside a node's box on geometry that is not in the node's
// subtree still pays for that node. EPO measures that overlap:
//
//   EPO = sum over nodes n of  C(n) * A(Q(n)) / A(S)
//
//   S     every included triangle of the scene; A(S) = their total (one-sided) area
//   Q(n)  the parts of triangles NOT in subtree(n) that lie inside n's box:
//         A(Q(n)) = sum_{t not in subtree(n)} area(t clipped to box(n))
//   C(n)  ct for an inner node, ci * count(n) for a leaf: the per-node costs of the
//         SAH (docs/results-schema.md), so a leaf costs the triangle tests it makes a ray do.
//         That is our reading of the paper's C(n), which it takes from its SAH; the
//         variant with C(leaf) = ci is reported too (leaf_unweighted), so either can
//         be compared with other tools.
//
// Exact up to double rounding: each triangle is clipped against the box's six planes
// (Sutherland-Hodgman 1974, closed half-spaces, so geometry lying on a box face counts
// as inside) and the area of the clipped polygon is taken in double.
//
// A triangle is "in subtree(n)" when some leaf below (or at) n references it. With
// spatial splits (Tree::spatial_splits) a triangle has several leaves; it is then in
// the subtree of every ancestor of any of them, whole, as the paper's definition on
// triangles reads.
//
// Fast by using the tree itself: each triangle walks down from the root into the
// nodes whose box overlaps its box; nodes that contain it in their subtree add
// nothing, and a node where its clipped area is 0 prunes its subtree (children's
// boxes lie inside). Parallel over triangles with oneTBB; per-chunk sums of a fixed
// chunk size are added in chunk order, so the result is bit-identical for every
// thread count.
#pragma once

#include <cstdint>

#include "core/executor.hpp"
#include "core/scene.hpp"
#include "core/tree.hpp"

namespace bvhlab {

struct EpoResult {
  double cost = 0.0;              // inner + leaf
  double inner = 0.0;             // ct * sum_inner A(Q(n)) / A(S)
  double leaf = 0.0;              // ci * sum_leaf count(n) * A(Q(n)) / A(S)
  double leaf_unweighted = 0.0;   // ci * sum_leaf A(Q(n)) / A(S)
  double total_area = 0.0;        // A(S); 0 (no area in the scene) makes every term 0
  float ct = 1.f, ci = 1.f;
};

// Runs in the caller's TBB arena (wrap in Executor::run to bound the threads).
// Throws InternalError on a malformed tree (child or reference index out of range).
EpoResult epo_cost(const Tree& tree, const Scene& scene, float ct = 1.f, float ci = 1.f);
EpoResult epo_cost(const Tree& tree, const Scene& scene, Executor& exec, float ct = 1.f, float ci = 1.f);

// Area of `tri` inside the closed box, in double (exposed for tests).
double clipped_area(const Triangle& tri, const Aabb& box);
double triangle_area(const Triangle& tri);

}  // namespace bvhlab
