// Triangle splitting before an LBVH build.
//
// Method (Karras & Aila 2013, "Fast parallel construction of high-quality bounding
// volume hierarchies", HPG, section 5): a triangle whose box is much larger than the
// triangle itself (long, thin, diagonal) makes every node above it large. Before the
// build, such triangles are cut into fragments along the planes of the Morton grid
// that the LBVH will split on, so that the fragments fall on both sides of those
// splits and each side's box shrinks. Per triangle the priority is
//   p = (2^i * (A_box - A_ideal))^(1/3)
// where A_box is the surface area of its box, A_ideal = |n_x| + |n_y| + |n_z| for
// n = (v1 - v0) x (v2 - v0) the surface area its boxes would approach if it were cut
// into infinitely many pieces, and i the Morton bit index of the most significant grid
// plane its box crosses (the paper's X = 2, Y = 1/3). A budget of floor(budget * n)
// extra fragments is shared by s_t = floor(k * p_t), with the largest k that keeps the
// sum within the budget (integer sums: the same for any thread count). A triangle that
// crosses no grid plane is never split.
//
// Splitting one triangle: the fragment (a convex polygon, the triangle clipped by the
// planes so far, at most 9 vertices) is cut, by core/clip.hpp's clip that EPO and sbvh
// share, at the most significant grid plane its box crosses, or at the middle of its
// longest axis when it crosses none; its
// remaining splits go to the two halves in proportion to their box areas. A fragment's
// box is its polygon's box rounded outward to float and clipped to the parent's box,
// with the cut plane (a float) as the shared face, so the fragments' boxes cover the
// triangle (docs/tree-format.md, invariant 2 with flag bit 0).
//
// This is our reading of the section; the paper's exact importance term and split
// distribution may differ. When to use it (measured, docs/builders.md): it lowers EPO
// on every scene tried, and the triangle tests per ray where polygons are large. It
// lowers SAH by 1-3% on closed, finely tessellated meshes and raises it on scenes
// with large polygons (conference +31% at 0.1), where fragments of huge floor and wall
// triangles, placed in Morton order beside small furniture, stretch the nodes above
// it. Ray speed there goes either way (conference primary rays +27%, classroom -21%),
// so it is off by default.
#pragma once

#include <cstdint>

#include "builders/detail/morton.hpp"
#include "core/scene.hpp"

namespace bvhlab::detail {

struct SplitInput {
  BuildInput input;        // one reference per fragment: ids repeat, bounds are fragment boxes
  uint32_t fragments = 0;  // references added (input.size() - the original count)
};

// The grid to cut and to code on: over the box of all triangles (the paper's scene
// box), not the centroid box that plain lbvh codes on. Fragments reach the triangles'
// extremes, and on a centroid-box grid they would be clamped into the edge cells,
// which puts pieces far apart next to each other in Morton order.
MortonGrid split_grid(const BuildInput& in, MortonBits bits);

// Fragments of the references of `in` (triangles of `scene`), in reference order and
// within a triangle in a fixed depth-first order. `budget` in [0, 1]: the most extra
// references, as a fraction of in.size().
SplitInput split_triangles(const Scene& scene, const BuildInput& in, double budget, const MortonGrid& grid);

}  // namespace bvhlab::detail
