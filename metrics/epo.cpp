// EPO (Aila, Karras, Laine 2013); the definition and the normalization are in epo.hpp.
#include "metrics/epo.hpp"
#include "core/parallel.hpp"

#include <tbb/parallel_for.h>

#include <array>
#include <cmath>
#include <vector>

#include "core/error.hpp"

namespace bvhlab {

namespace {

struct P3 {
  double c[3];
};

double polygon_area(const P3* p, int n) {
  double sx = 0.0, sy = 0.0, sz = 0.0;
  for (int i = 1; i + 1 < n; ++i) {
    const double ax = p[i].c[0] - p[0].c[0], ay = p[i].c[1] - p[0].c[1], az = p[i].c[2] - p[0].c[2];
    const double bx = p[i + 1].c[0] - p[0].c[0], by = p[i + 1].c[1] - p[0].c[1], bz = p[i + 1].c[2] - p[0].c[2];
    sx += ay * bz - az * by;
    sy += az * bx - ax * bz;
    sz += ax * by - ay * bx;
  }
  return 0.5 * std::sqrt(sx * sx + sy * sy + sz * sz);
}

// One Sutherland-Hodgman step: keep the part with sign * (p[axis] - plane) >= 0.
// A triangle clipped by 6 planes has at most 9 vertices.
// Not shared with detail/triangle_split.cpp's clip: this one computes a crossing
// whenever an edge's ends differ in "kept", so an edge from an outside vertex to one
// exactly on the plane adds a + (b - a) * 1 next to b; the split's clip only cuts edges
// whose ends are strictly on opposite sides. The extra point is b (and adds an exact
// zero to the area) wherever b - a is exact in double, as it is for float vertices;
// for vertices an earlier plane computed it may round away from b, so one rule for
// both is not known to keep EPO bits and fragment boxes.
int clip_plane(const P3* in, int n, P3* out, int axis, double plane, double sign) {
  int m = 0;
  for (int i = 0; i < n; ++i) {
    const P3& a = in[i];
    const P3& b = in[(i + 1) % n];
    const double da = sign * (a.c[axis] - plane), db = sign * (b.c[axis] - plane);
    if (da >= 0.0) out[m++] = a;
    if ((da >= 0.0) != (db >= 0.0)) {
      const double s = da / (da - db);
      P3 q;
      for (int k = 0; k < 3; ++k) q.c[k] = a.c[k] + (b.c[k] - a.c[k]) * s;
      q.c[axis] = plane;  // exactly on the plane, whatever the rounding of s
      out[m++] = q;
    }
  }
  return m;
}

bool overlaps(const Aabb& a, const Aabb& b) {
  return a.min.x <= b.max.x && b.min.x <= a.max.x && a.min.y <= b.max.y && b.min.y <= a.max.y &&
         a.min.z <= b.max.z && b.min.z <= a.max.z;
}

constexpr uint32_t kChunk = 1024;  // triangles per reduction chunk: fixed, so sums are deterministic

}  // namespace

double triangle_area(const Triangle& t) {
  const P3 p[3] = {{{t.v0.x, t.v0.y, t.v0.z}}, {{t.v1.x, t.v1.y, t.v1.z}}, {{t.v2.x, t.v2.y, t.v2.z}}};
  return polygon_area(p, 3);
}

double clipped_area(const Triangle& t, const Aabb& box) {
  std::array<P3, 16> a, b;
  a[0] = {{t.v0.x, t.v0.y, t.v0.z}};
  a[1] = {{t.v1.x, t.v1.y, t.v1.z}};
  a[2] = {{t.v2.x, t.v2.y, t.v2.z}};
  int n = 3;
  P3* in = a.data();
  P3* out = b.data();
  for (int axis = 0; axis < 3 && n > 0; ++axis) {
    n = clip_plane(in, n, out, axis, box.min[axis], 1.0);
    std::swap(in, out);
    if (n == 0) break;
    n = clip_plane(in, n, out, axis, box.max[axis], -1.0);
    std::swap(in, out);
  }
  return n >= 3 ? polygon_area(in, n) : 0.0;
}

EpoResult epo_cost(const Tree& tree, const Scene& scene, Executor& exec, float ct, float ci) {
  return exec.run([&] { return epo_cost(tree, scene, ct, ci); });
}

EpoResult epo_cost(const Tree& tree, const Scene& scene, float ct, float ci) {
  EpoResult r;
  r.ct = ct;
  r.ci = ci;
  const size_t nn = tree.nodes.size();
  if (nn == 0) return r;
  const uint32_t ntri = scene.triangle_count();

  // Pre-order numbering: n is an ancestor of (or is) m iff pre[n] <= pre[m] < pre[n] + size[n].
  // Children have larger indices (docs/tree-format.md), so sizes fill in a backward pass, numbers forward.
  std::vector<uint32_t> size(nn, 1), pre(nn, 0);
  for (size_t i = nn; i-- > 0;) {
    const Node& n = tree.nodes[i];
    if (n.is_leaf()) {
      BVHLAB_CHECK_LE(uint64_t(n.first) + n.count, uint64_t(tree.refs.size()));
    } else {
      BVHLAB_CHECK_LT(uint64_t(i), uint64_t(n.first));
      BVHLAB_CHECK_LT(uint64_t(n.first) + 1, uint64_t(nn));
      size[i] = 1 + size[n.first] + size[n.first + 1];
    }
  }
  for (size_t i = 0; i < nn; ++i) {
    const Node& n = tree.nodes[i];
    if (!n.is_leaf()) {
      pre[n.first] = pre[i] + 1;
      pre[n.first + 1] = pre[i] + 1 + size[n.first];
    }
  }
  // For each triangle, the pre-order numbers of the leaves that reference it (CSR).
  std::vector<uint32_t> off(size_t(ntri) + 1, 0);
  for (uint32_t id : tree.refs) {
    BVHLAB_CHECK_LT(id, ntri);
    ++off[id + 1];
  }
  for (uint32_t i = 0; i < ntri; ++i) off[i + 1] += off[i];
  std::vector<uint32_t> leaf_pre(tree.refs.size());
  {
    std::vector<uint32_t> fill(off.begin(), off.end() - 1);
    for (size_t i = 0; i < nn; ++i) {
      const Node& n = tree.nodes[i];
      if (n.is_leaf())
        for (uint32_t k = n.first; k < n.first + n.count; ++k) leaf_pre[fill[tree.refs[k]]++] = pre[i];
    }
  }

  std::vector<double> areas(ntri, 0.0);
  double total = 0.0;
  for (uint32_t i = 0, e = 0; i < ntri; ++i) {
    if (e < scene.excluded.size() && scene.excluded[e] == i) { ++e; continue; }
    areas[i] = triangle_area(scene.triangles[i]);
    total += areas[i];
  }
  r.total_area = total;
  if (!(total > 0.0)) return r;

  const uint32_t chunks = (ntri + kChunk - 1) / kChunk;
  struct Sums {
    double inner = 0.0, leaf = 0.0, leaf_unweighted = 0.0;
  };
  std::vector<Sums> sums(chunks);
  par::for_each_index(chunks, [&](uint32_t c) {
    Sums s;
    std::vector<uint32_t> stack;
    stack.reserve(128);
    const uint32_t end = std::min(ntri, (c + 1) * kChunk);
    for (uint32_t ti = c * kChunk; ti < end; ++ti) {
      if (!(areas[ti] > 0.0)) continue;  // zero area (or excluded): nothing to overlap
      const Triangle& tri = scene.triangles[ti];
      const Aabb tb = tri.bounds();
      const uint32_t* lp = leaf_pre.data() + off[ti];
      const uint32_t lc = off[ti + 1] - off[ti];
      stack.clear();
      stack.push_back(0);
      while (!stack.empty()) {
        const uint32_t ni = stack.back();
        stack.pop_back();
        const Node& n = tree.nodes[ni];
        if (!overlaps(tb, n.bounds)) continue;
        bool in_subtree = false;
        for (uint32_t k = 0; k < lc; ++k) in_subtree |= (lp[k] - pre[ni]) < size[ni];  // unsigned wrap
        if (!in_subtree) {
          const double a = n.bounds.contains(tb) ? areas[ti] : clipped_area(tri, n.bounds);
          if (a == 0.0) continue;  // the children's boxes lie inside: they see nothing either
          if (n.is_leaf()) {
            s.leaf += a * n.count;
            s.leaf_unweighted += a;
          } else {
            s.inner += a;
          }
        }
        if (!n.is_leaf()) {
          stack.push_back(n.first + 1);
          stack.push_back(n.first);
        }
      }
    }
    sums[c] = s;
  });
  Sums t;
  for (const Sums& s : sums) {  // fixed order: deterministic whatever the thread count
    t.inner += s.inner;
    t.leaf += s.leaf;
    t.leaf_unweighted += s.leaf_unweighted;
  }
  r.inner = ct * t.inner / total;
  r.leaf = ci * t.leaf / total;
  r.leaf_unweighted = ci * t.leaf_unweighted / total;
  r.cost = r.inner + r.leaf;
  return r;
}

}  // namespace bvhlab
