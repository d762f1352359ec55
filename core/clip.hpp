// Clipping a triangle, or a convex piece of one, against axis-aligned planes, in double
// (Sutherland & Hodgman 1974, "Reentrant polygon clipping", CACM 17(1)).
//
// The one routine behind every clip in bvhlab: EPO's clipped areas (metrics/epo.cpp),
// the fragments of lbvh:split (builders/detail/triangle_split.cpp) and the chopped
// binning and reference splits of sbvh (builders/sbvh.cpp). One rule for all three, so
// a piece that sbvh puts in a box is the piece EPO measures there.
//
// The rule: a vertex on the plane belongs to both sides; an edge adds a crossing point
// only when its ends lie strictly on opposite sides, and that point's coordinate on the
// clip axis is set to the plane exactly, whatever the rounding of the interpolation.
// So a piece never extends past its plane, and an edge ending on the plane adds no
// second, rounded copy of its end (EPO's clip once did add one; it only ever added an
// exact zero, or one rounded away from the end by an ulp of double, to the area).
#pragma once

#include <array>
#include <bit>
#include <cstdint>
#include <cmath>
#include <limits>

#include "core/geometry.hpp"

namespace bvhlab {

struct ClipVertex {
  double v[3];
};

// A triangle clipped by the six planes of a box has at most 9 vertices; the spare room
// absorbs vertices that rounding puts twice. A clip that would overflow reports it.
inline constexpr int kMaxClipVertices = 32;

struct ClipPolygon {
  std::array<ClipVertex, kMaxClipVertices> p;
  int n = 0;

  static ClipPolygon of(const Triangle& t) {
    ClipPolygon q;
    q.n = 3;
    for (int a = 0; a < 3; ++a) {
      q.p[0].v[a] = t.v0[a];
      q.p[1].v[a] = t.v1[a];
      q.p[2].v[a] = t.v2[a];
    }
    return q;
  }
};

// Splits `in` at the plane x[axis] = pos into the part with x <= pos (`below`) and the
// part with x >= pos (`above`); either may be null when the caller wants one side.
// `in` must not alias an output. Returns false when an output would overflow
// kMaxClipVertices (the outputs are then unusable).
bool clip_polygon(const ClipPolygon& in, int axis, double pos, ClipPolygon* below, ClipPolygon* above);

// Box of the vertices, in double; an empty polygon gives lo = +inf, hi = -inf.
void polygon_bounds(const ClipPolygon& q, double lo[3], double hi[3]);

// Area of the (planar, convex) polygon, in double; 0 for fewer than 3 vertices.
double polygon_area(const ClipPolygon& q);

// The next float towards -inf / +inf: std::nextafter's results (zeros, infinities and
// NaN included) without its library call, which was a tenth of sbvh's build time.
inline float next_below(float f) {
  if (!(f > -std::numeric_limits<float>::infinity())) return f;  // -inf, NaN
  if (f == 0.f) return -std::numeric_limits<float>::denorm_min();
  const uint32_t u = std::bit_cast<uint32_t>(f);
  return std::bit_cast<float>(f > 0.f ? u - 1 : u + 1);
}
inline float next_above(float f) { return -next_below(-f); }

// The float nearest x on the side that keeps a double box inside the float box.
inline float round_down(double x) {
  const float f = float(x);
  return double(f) > x ? next_below(f) : f;
}
inline float round_up(double x) {
  const float f = float(x);
  return double(f) < x ? next_above(f) : f;
}

}  // namespace bvhlab
