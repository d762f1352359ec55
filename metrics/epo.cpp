// EPO (Aila, Karras, Laine 2013); the definition and the normalization are in epo.hpp.
#include "metrics/epo.hpp"
#include "core/parallel.hpp"

#include <tbb/parallel_for.h>

#include <array>
#include <cmath>
#include <vector>

#include "core/clip.hpp"
#include "core/error.hpp"

namespace bvhlab {

namespace {

bool overlaps(const Aabb& a, const Aabb& b) {
  return a.min.x <= b.max.x && b.min.x <= a.max.x && a.min.y <= b.max.y && b.min.y <= a.max.y &&
         a.min.z <= b.max.z && b.min.z <= a.max.z;
}

constexpr uint32_t kChunk = 1024;  // triangles per reduction chunk: fixed, so sums are deterministic

}  // namespace

double triangle_area(const Triangle& t) { return polygon_area(ClipPolygon::of(t)); }

// The triangle against the box's six closed half-spaces, by the clip of core/clip.hpp
// that sbvh and lbvh:split cut their fragments with; geometry on a face counts as inside.
double clipped_area(const Triangle& t, const Aabb& box) {
  ClipPolygon a = ClipPolygon::of(t), b;
  ClipPolygon* in = &a;
  ClipPolygon* out = &b;
  for (int axis = 0; axis < 3; ++axis) {
    // A convex piece of a triangle clipped by a box has at most 9 vertices, far from
    // kMaxClipVertices; the checks guard the rule, not a case that is known to occur.
    BVHLAB_CHECK(clip_polygon(*in, axis, box.min[axis], nullptr, out));
    std::swap(in, out);
    if (in->n == 0) break;
    BVHLAB_CHECK(clip_polygon(*in, axis, box.max[axis], out, nullptr));
    std::swap(in, out);
    if (in->n == 0) break;
  }
  return in->n >= 3 ? polygon_area(*in) : 0.0;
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
