// Sutherland-Hodgman against one axis plane; the rule is in clip.hpp.
#include "core/clip.hpp"

namespace bvhlab {

bool clip_polygon(const ClipPolygon& in, int axis, double pos, ClipPolygon* below, ClipPolygon* above) {
  if (below) below->n = 0;
  if (above) above->n = 0;
  auto push = [](ClipPolygon* o, const ClipVertex& v) {
    if (!o) return true;
    if (o->n == kMaxClipVertices) return false;
    o->p[o->n++] = v;
    return true;
  };
  for (int k = 0; k < in.n; ++k) {
    const ClipVertex& a = in.p[k];
    const ClipVertex& b = in.p[k + 1 == in.n ? 0 : k + 1];
    const double da = a.v[axis] - pos, db = b.v[axis] - pos;
    if (da <= 0 && !push(below, a)) return false;
    if (da >= 0 && !push(above, a)) return false;
    if ((da < 0 && db > 0) || (da > 0 && db < 0)) {
      const double t = da / (da - db);
      ClipVertex x;
      for (int c = 0; c < 3; ++c) x.v[c] = a.v[c] + (b.v[c] - a.v[c]) * t;
      x.v[axis] = pos;
      if (!push(below, x) || !push(above, x)) return false;
    }
  }
  return true;
}

void polygon_bounds(const ClipPolygon& q, double lo[3], double hi[3]) {
  for (int a = 0; a < 3; ++a) {
    lo[a] = std::numeric_limits<double>::infinity();
    hi[a] = -std::numeric_limits<double>::infinity();
  }
  for (int k = 0; k < q.n; ++k)
    for (int a = 0; a < 3; ++a) {
      lo[a] = std::min(lo[a], q.p[k].v[a]);
      hi[a] = std::max(hi[a], q.p[k].v[a]);
    }
}

// Half the length of the summed fan cross products: exact for a planar polygon up to
// rounding, whatever vertex the fan starts from.
double polygon_area(const ClipPolygon& q) {
  const ClipVertex* p = q.p.data();
  double sx = 0.0, sy = 0.0, sz = 0.0;
  for (int i = 1; i + 1 < q.n; ++i) {
    const double ax = p[i].v[0] - p[0].v[0], ay = p[i].v[1] - p[0].v[1], az = p[i].v[2] - p[0].v[2];
    const double bx = p[i + 1].v[0] - p[0].v[0], by = p[i + 1].v[1] - p[0].v[1], bz = p[i + 1].v[2] - p[0].v[2];
    sx += ay * bz - az * by;
    sy += az * bx - ax * bz;
    sz += ax * by - ay * bx;
  }
  return 0.5 * std::sqrt(sx * sx + sy * sy + sz * sz);
}

}  // namespace bvhlab
